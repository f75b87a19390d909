"""Curve tools shared by the load–displacement analyses (indentation, bending): pure functions.

* :func:`segmented_fit` — the end of the linear (elastic) part of a loading
  curve, objectively: a continuous two-segment linear fit (segmented
  regression; the breakpoint minimises the squared residuals over all
  samples up to ``fit_to`` of the largest abscissa), with a 95 % confidence
  interval of the breakpoint from the profile of the residual sum of squares
  (an F test for the one extra parameter: Muggeo 2003; Hudson 1966).  The
  slope of the first segment is the elastic stiffness.
* :func:`toe_segmented_fit` — the same with a toe: a continuous
  three-segment fit (toe, elastic part, beyond the elastic limit), as the
  toe compensation of flexural tests (ASTM D790, ISO 178: the elastic line
  extended to zero force defines the corrected zero).  A first segment
  steeper than ``toe_ratio`` of the elastic slope is no toe.
* :func:`limit_profile` — the fits constrained at each breakpoint inside
  the limit's interval, and the fits of smaller windows: what a property
  read at the limit (a stiffness, a modulus, a stress) is evaluated over to
  get the interval it inherits from the limit.
* :func:`phases` — loading and unloading samples of a record in time order.
* :func:`read_xy_table` — two columns from a CSV with a header or a
  whitespace-separated number table such as a LIGGGHTS ``fix print`` file.
"""

from __future__ import annotations

import io
import math

import numpy as np

from demwf.errors import InputError


def _hinge_sse(x, y, b):
    """Least squares of y = c + S x + D max(x - b, 0); returns (sse, (c, S, D))."""
    X = np.column_stack([np.ones_like(x), x, np.maximum(x - b, 0.0)])
    coef, *_ = np.linalg.lstsq(X, y, rcond=None)
    r = y - X @ coef
    return float(r @ r), coef


def _sorted_part(x, y, fit_to, need, what):
    """The samples up to ``fit_to`` of the largest x, sorted by x; at least ``need`` of them."""
    x = np.asarray(x, float)
    y = np.asarray(y, float)
    keep = x <= fit_to * x.max()
    x, y = x[keep], y[keep]
    if len(x) < need:
        raise ValueError(f"{len(x)} loading samples, at least {need} are needed for {what}")
    order = np.argsort(x, kind="stable")
    return x[order], y[order]


#: a breakpoint counts only when the slope changes by this fraction and the F test says so (see segmented_fit)
MIN_CHANGE = 0.1
#: each segment holds at least this fraction of the samples (and ``min_points``)
MIN_FRACTION = 0.15


def _line(x, y):
    """Least-squares line: (sse, intercept, slope, slope standard error)."""
    X = np.column_stack([np.ones_like(x), x])
    c, *_ = np.linalg.lstsq(X, y, rcond=None)
    r = y - X @ c
    n = len(x)
    cov = (r @ r) / max(n - 2, 1) * np.linalg.inv(X.T @ X) if n > 2 else np.full((2, 2), np.nan)
    return float(r @ r), float(c[0]), float(c[1]), float(math.sqrt(cov[1, 1]))


def _significant(sse_less, sse_more, extra, n, params, change) -> bool:
    """Does the model with ``extra`` more parameters fit significantly better (F test, 95 %), with a slope change
    of at least MIN_CHANGE?"""
    from scipy.stats import f as f_dist

    if change < MIN_CHANGE:
        return False
    dof = max(n - params, 1)
    if sse_more <= 1e-300:
        return sse_less > 1e-300
    return (sse_less - sse_more) / extra / (sse_more / dof) > float(f_dist.ppf(0.95, extra, dof))


def _min_points(n, min_points):
    return max(min_points, int(math.ceil(MIN_FRACTION * n)))


def segmented_fit(x, y, fit_to: float = 1.0, min_points: int = 5) -> dict:
    """Continuous two-segment linear fit of a loading curve (see the module docstring).

    Parameters
    ----------
    x, y : arrays
        Loading samples: displacement [m] (any order), force [N].
    fit_to : float
        Fit the samples up to this fraction of the largest displacement.
    min_points : int
        At least this many samples (and MIN_FRACTION of them) on each side of
        the breakpoint.

    Returns
    -------
    dict
        ``breakpoint`` [m], ``breakpoint_low`` / ``breakpoint_high`` [m] (95 %
        interval), ``breakpoint_force`` [N] (the fitted force there),
        ``slope`` [N/m] (first segment), ``slope_stderr`` [N/m] (of a straight
        line through the samples before the breakpoint), ``post_slope``
        [N/m], ``samples_before``, ``limit`` (bool), ``profile`` (the fit
        constrained at each breakpoint inside the interval: a dict of arrays
        ``breakpoint``, ``slope`` and ``force``, from which a property that
        depends on the limit gets its own interval).  When two segments do
        not fit significantly better than one line (F test, 95 %) or the
        slope changes by less than MIN_CHANGE, the curve has no elastic limit
        within the record: ``limit`` is False, the breakpoint numbers are NaN
        and the slope is that of the line through all samples.

    Raises
    ------
    ValueError
        Fewer than ``2 min_points + 1`` samples.
    """
    from scipy.stats import f as f_dist

    x, y = _sorted_part(x, y, fit_to, 2 * min_points + 1, "the elastic limit")
    n = len(x)
    min_points = _min_points(n, min_points)
    cand = x[min_points:n - min_points]
    sse = np.array([_hinge_sse(x, y, b)[0] for b in cand])
    k = int(np.argmin(sse))
    # refine between the neighbouring candidates (the SSE is piecewise smooth in b)
    lo_b, hi_b = cand[max(k - 1, 0)], cand[min(k + 1, len(cand) - 1)]
    for _ in range(60):
        m1, m2 = lo_b + (hi_b - lo_b) / 3, hi_b - (hi_b - lo_b) / 3
        if _hinge_sse(x, y, m1)[0] < _hinge_sse(x, y, m2)[0]:
            hi_b = m2
        else:
            lo_b = m1
    b = 0.5 * (lo_b + hi_b)
    sse_b, coef = _hinge_sse(x, y, b)
    dof = n - 4
    s2 = sse_b / max(dof, 1)
    crit = sse_b + s2 * float(f_dist.ppf(0.95, 1, max(dof, 1)))
    inside = cand[sse <= crit]
    low = float(min(inside.min(), b)) if len(inside) else b
    high = float(max(inside.max(), b)) if len(inside) else b
    before = x <= b
    stderr = math.nan
    if before.sum() > 2:
        X = np.column_stack([np.ones(before.sum()), x[before]])
        c, *_ = np.linalg.lstsq(X, y[before], rcond=None)
        r = y[before] - X @ c
        cov = (r @ r) / (before.sum() - 2) * np.linalg.inv(X.T @ X)
        stderr = float(math.sqrt(cov[1, 1]))
    c0, S, D = (float(v) for v in coef)
    sse_l, _, S_l, se_l = _line(x, y)
    if not _significant(sse_l, sse_b, 2, n, 4, abs(D) / max(abs(S), abs(S + D), 1e-300)):
        nan = math.nan
        return {"breakpoint": nan, "breakpoint_force": nan, "breakpoint_low": nan, "breakpoint_high": nan,
                "slope": S_l, "slope_stderr": se_l, "post_slope": nan, "samples_before": n, "limit": False,
                "profile": _profile([nan], [S_l], [nan])}
    fits = [(bi, _hinge_sse(x, y, bi)[1]) for bi in np.append(inside, b)]
    profile = _profile([bi for bi, _ in fits], [c[1] for _, c in fits], [c[0] + c[1] * bi for bi, c in fits])
    return {"breakpoint": float(b), "breakpoint_force": c0 + S * b, "breakpoint_low": low, "breakpoint_high": high,
            "slope": S, "slope_stderr": stderr, "post_slope": S + D, "samples_before": int(before.sum()),
            "limit": True, "profile": profile}


#: smaller fit windows (fractions of the largest abscissa) whose fits also bound what is read at the elastic limit
WINDOWS = (0.8, 0.9)


def limit_profile(fit, x, y, main: dict, windows=WINDOWS) -> tuple[dict, bool]:
    """The elastic limit's profile over its 95 % interval and over smaller fit windows, and whether it is stable.

    A loading curve that softens gradually has no sharp limit: the fitted breakpoint can jump between two
    near-equal minima when the fitted part shrinks by a tenth (E2 full beds: 59 or 205 um on one bed).  A
    property read at the limit is then only known to within what those fits give.

    Parameters
    ----------
    fit : callable
        The fit, ``fit(x, y, fit_to=w)`` (:func:`segmented_fit`, :func:`toe_segmented_fit`).
    x, y : arrays
        The samples ``main`` was fitted to.
    main : dict
        The fit of all of them.
    windows : tuple of float
        The other fit windows.

    Returns
    -------
    profile : dict
        ``main``'s profile joined with each window's (``breakpoint``, ``slope``, ``force`` arrays).
    stable : bool
        The 95 % interval of every window that finds a limit overlaps ``main``'s (and none finds one where
        ``main`` has none; a smaller window may well miss a limit near the end of the record).
    """
    parts, stable = [main["profile"]], True
    for w in windows:
        try:
            o = fit(x, y, fit_to=w)
        except ValueError:  # too few samples in the window
            continue
        parts.append(o["profile"])
        if o["limit"] and not (main["limit"] and o["breakpoint_high"] >= main["breakpoint_low"]
                               and o["breakpoint_low"] <= main["breakpoint_high"]):
            stable = False
    return {k: np.concatenate([p[k] for p in parts]) for k in parts[0]}, stable


def value_range(values) -> tuple[float, float]:
    """(min, max) of the finite ``values``; NaN, NaN when there are none."""
    v = np.asarray(values, float)
    v = v[np.isfinite(v)]
    return (float(v.min()), float(v.max())) if len(v) else (math.nan, math.nan)


def _profile(breakpoints, slopes, forces) -> dict:
    """The fit constrained at each breakpoint inside its 95 % interval: ``breakpoint`` [m], the elastic ``slope``
    [N/m] and the fitted ``force`` there [N], as arrays (what a property that depends on the elastic limit is
    evaluated over to give its own interval; without a limit, the line's slope with NaN breakpoint and force)."""
    return {"breakpoint": np.asarray(breakpoints, float), "slope": np.asarray(slopes, float),
            "force": np.asarray(forces, float)}


def _sse_basis(x, y, knots):
    X = np.column_stack([np.ones_like(x), x] + [np.maximum(x - b, 0.0) for b in knots])
    coef, *_ = np.linalg.lstsq(X, y, rcond=None)
    r = y - X @ coef
    return float(r @ r), coef


def toe_segmented_fit(x, y, fit_to: float = 1.0, min_points: int = 5, toe_ratio: float = 0.5,
                      grid: int = 40) -> dict:
    """Continuous three-segment fit (toe, elastic part, post-yield) of a loading curve (module docstring).

    Returns the keys of :func:`segmented_fit` for the elastic part (``slope``
    its slope, ``breakpoint`` the elastic limit, with its 95 % interval from
    the residual profile at the fitted toe end) and ``toe_end`` [m] (the
    first breakpoint, or the first sample when there is no toe),
    ``zero_offset`` [m] (where the elastic line reaches zero force: the
    corrected zero), ``toe`` (bool).
    """
    from scipy.stats import f as f_dist

    x, y = _sorted_part(x, y, fit_to, 3 * min_points + 2, "a toe and an elastic limit")
    n = len(x)
    min_points = _min_points(n, min_points)
    idx = np.unique(np.linspace(min_points, n - min_points - 1, min(grid, n - 2 * min_points)).astype(int))
    best = (math.inf, 0, 0)
    for a in idx:
        for b in idx[idx >= a + min_points]:
            e = _sse_basis(x, y, (x[a], x[b]))[0]
            if e < best[0]:
                best = (e, a, b)
    _, a, b = best
    step = max(1, int(idx[1] - idx[0])) if len(idx) > 1 else 1
    fine_a = range(max(min_points, a - step), min(n - 2 * min_points, a + step) + 1)
    fine_b = range(max(min_points, b - step), min(n - min_points - 1, b + step) + 1)
    best = min(((_sse_basis(x, y, (x[i], x[j]))[0], i, j) for i in fine_a for j in fine_b if j >= i + min_points),
               default=best)
    sse_b, a, b = best
    b1, b2 = float(x[a]), float(x[b])
    _, (c0, S0, D1, D2) = _sse_basis(x, y, (b1, b2))
    S = S0 + D1
    dof = max(n - 6, 1)
    crit = sse_b + sse_b / dof * float(f_dist.ppf(0.95, 1, dof))
    cand = np.arange(a + min_points, n - min_points)
    prof = np.array([_sse_basis(x, y, (b1, x[j]))[0] for j in cand])
    inside = x[cand[prof <= crit]]
    # a toe with an elastic limit only where three segments fit significantly better than two (F test, two
    # more parameters) and the first is softer; a toe without a limit is a two-segment fit that starts soft
    two = segmented_fit(x, y, min_points=min_points)
    sse2 = _hinge_sse(x, y, two["breakpoint"])[0] if two["limit"] else _line(x, y)[0]
    p2 = 4 if two["limit"] else 2
    if not (_significant(sse2, sse_b, 6 - p2, n, 6, abs(D2) / max(abs(S), 1e-300)) and S0 < toe_ratio * S):
        if two["limit"] and two["slope"] < toe_ratio * two["post_slope"]:
            b1 = two["breakpoint"]
            rest = x >= b1
            _, c, Sr, se = _line(x[rest], y[rest])
            nan = math.nan
            return {"breakpoint": nan, "breakpoint_force": nan, "breakpoint_low": nan, "breakpoint_high": nan,
                    "slope": Sr, "slope_stderr": se, "post_slope": nan, "samples_before": int(rest.sum()),
                    "limit": False, "toe": True, "toe_end": b1, "zero_offset": -c / Sr if Sr > 0 else 0.0,
                    "profile": _profile([nan], [Sr], [nan])}
        if two["limit"]:
            x0 = two["breakpoint"] - two["breakpoint_force"] / two["slope"] if two["slope"] > 0 else 0.0
        else:
            _, c, Sl, _ = _line(x, y)
            x0 = -c / Sl if Sl > 0 else 0.0
        return dict(two, toe=False, toe_end=float(x[0]), zero_offset=float(x0))
    toe = True
    y1 = c0 + S0 * b1
    mid = slice(a, b + 1)
    X = np.column_stack([np.ones(b + 1 - a), x[mid]])
    cm, *_ = np.linalg.lstsq(X, y[mid], rcond=None)
    rm = y[mid] - X @ cm
    stderr = float(math.sqrt((rm @ rm) / max(b - a - 1, 1) * np.linalg.inv(X.T @ X)[1, 1]))
    fits = [(bj, _sse_basis(x, y, (b1, bj))[1]) for bj in np.append(inside, b2)]
    profile = _profile([bj for bj, _ in fits], [c[1] + c[2] for _, c in fits],
                       [c[0] + c[1] * b1 + (c[1] + c[2]) * (bj - b1) for bj, c in fits])
    return {"breakpoint": b2, "breakpoint_force": float(y1 + S * (b2 - b1)),
            "breakpoint_low": float(min(inside.min(), b2)) if len(inside) else b2,
            "breakpoint_high": float(max(inside.max(), b2)) if len(inside) else b2,
            "slope": float(S), "slope_stderr": stderr, "post_slope": float(S + D2),
            "samples_before": int(b - a), "limit": True, "toe": toe, "toe_end": b1,
            "zero_offset": float(b1 - y1 / S) if S > 0 else 0.0, "profile": profile}


def phases(h) -> tuple[np.ndarray, np.ndarray]:
    """Loading and unloading masks of a record in time order: loading up to the first sample at the largest
    depth; unloading from the last sample at the largest depth on (a hold between belongs to neither)."""
    h = np.asarray(h, float)
    top = np.nonzero(h >= h.max() - 1e-12 * max(abs(h.max()), 1e-300))[0]
    idx = np.arange(len(h))
    return (idx <= top[0]) & (h >= 0), idx >= top[-1]


def read_xy_table(path, x_column=None, y_column=None, x_name: str = "depth", y_name: str = "force"):
    """Two columns (x, y) of a table, as read (no unit conversion).

    A file whose first data line is not all numbers is a CSV with a header:
    the columns are named by ``x_column`` / ``y_column`` or found as the
    first column whose name starts with ``x_name`` / ``y_name``.  Otherwise
    it is a number table ('#' comment lines, separated by blanks or commas,
    e.g. a LIGGGHTS ``fix print`` file) and the columns are 0-based indices
    (default 0 and 1).  Errors name the file, the row and the column.
    """
    import pandas as pd

    text = open(path, errors="replace").read()
    lines = [ln for ln in text.splitlines() if ln.strip() and not ln.lstrip().startswith("#")]
    if not lines:
        raise InputError(f"FILE = {str(path)!r}: no data lines")
    first = lines[0].replace(",", " ").split()
    if not all(_is_number(v) for v in first):
        df = pd.read_csv(io.StringIO("\n".join(lines)), sep=None, engine="python")
        df.columns = [c.strip() for c in df.columns]
        out = []
        for name, col in ((x_name, x_column), (y_name, y_column)):
            col = col or next((c for c in df.columns if c.lower().startswith(name)), None)
            if col is None or col not in df.columns:
                raise InputError(f"FILE = {str(path)!r}: no {name} column (columns: {', '.join(df.columns)}); "
                                 f"name it with --{name}-column")
            v = pd.to_numeric(df[col], errors="coerce").to_numpy(float)
            bad = np.nonzero(~np.isfinite(v))[0]
            if len(bad):
                raise InputError(f"FILE = {str(path)!r}: row {bad[0] + 1} column {col}: not a number "
                                 f"({df[col].iloc[bad[0]]!r})")
            out.append(v)
        return out[0], out[1]
    try:
        a = np.loadtxt(io.StringIO("\n".join(ln.replace(",", " ") for ln in lines)), ndmin=2)
    except ValueError as exc:
        raise InputError(f"FILE = {str(path)!r}: not a number table ({exc})") from None
    xi, yi = int(x_column or 0), int(y_column or 1)
    if max(xi, yi) >= a.shape[1]:
        raise InputError(f"FILE = {str(path)!r}: {a.shape[1]} columns; --{x_name}-column {xi}, --{y_name}-column "
                         f"{yi}: allowed range [0, {a.shape[1] - 1}]")
    for name, col in ((x_name, xi), (y_name, yi)):
        bad = np.nonzero(~np.isfinite(a[:, col]))[0]
        if len(bad):
            raise InputError(f"FILE = {str(path)!r}: data row {bad[0] + 1} column {col} ({name}): not a finite "
                             f"number ({a[bad[0], col]})")
    return a[:, xi], a[:, yi]


def _is_number(v) -> bool:
    try:
        float(v)
        return True
    except ValueError:
        return False
