"""Cylindrical indentation of a bed: pure functions of a load–depth record (and particle frames).

Conventions: depth ``h`` [m] is how far the indenter's lowest line has moved
below the point of first contact (positive into the bed); force ``F`` [N]
is the indenter's vertical load (positive pushing down on the bed); ``R`` [m]
is the indenter radius, ``w`` [m] its length in contact (the periodic width).

What each function computes, and from which source:

* :func:`elastic_limit` — the end of the elastic part of the loading curve,
  objectively: a continuous two-segment linear fit (segmented regression;
  the breakpoint minimises the squared residuals over all samples up to
  ``fit_to`` of the peak depth), with a 95 % confidence interval of the
  breakpoint from the profile of the residual sum of squares (an F test for
  the one extra parameter: Muggeo 2003; Hudson 1966).  The slope of the
  first segment is the loading stiffness ``S``.
* :func:`projected_area` — the source's area function ``A = pi (2 R h - h^2)``
  (the cylinder treated as a cross-section of a spherical indentation), with
  ``indentation_modulus`` ``E = sqrt(pi) / (2 sqrt(A)) S`` (Oliver & Pharr
  1992, eq. 1 with beta = 1, as the source used it) and Tabor's yield
  ``sigma_y = p_m / 1.07`` with ``p_m = F_y / A_y`` at the elastic limit;
  the Mesarovic–Fleck marker ``a/R = 0.16`` (fully developed plasticity,
  Mesarovic & Fleck 1999) at ``h = R - sqrt(R^2 - (0.16 R)^2)``.
* :func:`oliver_pharr` — the power law ``P = alpha (h - h_f)^m`` fitted to
  the upper part of the unloading curve (Oliver & Pharr 1992), the unloading
  stiffness at peak load ``S_u = m alpha (h_max - h_f)^(m-1)``, the contact
  depth ``h_c = h_max - eps P_max / S_u`` (eps = 0.75, a paraboloid), and
  the modulus and hardness from ``A(h_c)``; ``resolved = False`` (and NaN
  numbers) when the unloading is not resolved: too few samples above the
  fit's lower load, an elastic recovery below ``min_recovery``, or a curve
  that is not a power law (the exponent at a bound of 1..4, or R^2 < 0.98 —
  creep during the unloading does that).
* :func:`contact_half_width` — half the width of the contact measured from
  the particles touching the indenter; with it the line-contact hardness
  ``F / (2 a w)`` and the plane-strain Hertz estimate ``E* = 4 P' R /
  (pi a^2)``, ``P' = F / w`` (Johnson 1985, eq. 5.40, a cylinder pressed
  into a half-space).
"""

from __future__ import annotations

import math

import numpy as np

#: the Mesarovic–Fleck ratio a/R at which plasticity is fully developed
MESAROVIC_FLECK = 0.16
#: Tabor's constraint factor (mean pressure / yield stress) as the source used it
TABOR = 1.07
#: Oliver–Pharr geometry constant of the contact depth (paraboloid of revolution)
EPSILON_PARABOLOID = 0.75
#: the power-law exponent's fit bounds (Oliver & Pharr found 1.2-1.6) and the least acceptable R^2
M_BOUNDS = (1.0, 4.0)
MIN_R2 = 0.98


def projected_area(h, R):
    """The source's projected contact area ``pi (2 R h - h^2)`` [m^2] at depth ``h`` [m] (0 for h <= 0)."""
    h = np.clip(np.asarray(h, float), 0.0, 2.0 * R)
    return math.pi * (2.0 * R * h - h * h)


def indentation_modulus(S, h, R) -> float:
    """``sqrt(pi) / (2 sqrt(A(h))) S`` [Pa] from a stiffness ``S`` [N/m] at depth ``h`` [m]."""
    A = float(projected_area(h, R))
    return math.sqrt(math.pi) / (2.0 * math.sqrt(A)) * S if A > 0 else math.nan


def mesarovic_fleck_depth(R) -> float:
    """Depth [m] at which the area-function radius ``sqrt(2 R h - h^2)`` reaches 0.16 R."""
    return R - math.sqrt(R * R - (MESAROVIC_FLECK * R) ** 2)


def _hinge_sse(h, F, b):
    """Least squares of F = c + S h + D max(h - b, 0); returns (sse, c, S, D)."""
    X = np.column_stack([np.ones_like(h), h, np.maximum(h - b, 0.0)])
    coef, *_ = np.linalg.lstsq(X, F, rcond=None)
    r = F - X @ coef
    return float(r @ r), coef


def elastic_limit(h, F, fit_to: float = 1.0, min_points: int = 5) -> dict:
    """The elastic limit of a loading curve by a continuous two-segment fit (see the module docstring).

    Parameters
    ----------
    h, F : arrays
        Loading samples, depth [m] increasing, force [N].
    fit_to : float
        Fit the samples up to this fraction of the largest depth.
    min_points : int
        At least this many samples on each side of the breakpoint.

    Returns
    -------
    dict
        ``elastic_limit_depth`` [m], ``elastic_limit_force`` [N] (the fitted
        force there), ``elastic_limit_depth_low`` / ``_high`` [m] (95 %
        interval), ``indentation_stiffness`` [N/m] (first slope),
        ``indentation_stiffness_stderr`` [N/m], ``post_yield_stiffness``
        [N/m], ``elastic_samples``.
    """
    h = np.asarray(h, float)
    F = np.asarray(F, float)
    keep = h <= fit_to * h.max()
    h, F = h[keep], F[keep]
    n = len(h)
    if n < 2 * min_points + 1:
        raise ValueError(f"elastic_limit: {n} loading samples, at least {2 * min_points + 1} are needed")
    order = np.argsort(h)
    h, F = h[order], F[order]
    cand = h[min_points:n - min_points]
    sse = np.array([_hinge_sse(h, F, b)[0] for b in cand])
    k = int(np.argmin(sse))
    # refine between the neighbouring candidates (the SSE is piecewise smooth in b)
    lo_b, hi_b = cand[max(k - 1, 0)], cand[min(k + 1, len(cand) - 1)]
    for _ in range(60):
        m1, m2 = lo_b + (hi_b - lo_b) / 3, hi_b - (hi_b - lo_b) / 3
        if _hinge_sse(h, F, m1)[0] < _hinge_sse(h, F, m2)[0]:
            hi_b = m2
        else:
            lo_b = m1
    b = 0.5 * (lo_b + hi_b)
    sse_b, coef = _hinge_sse(h, F, b)
    dof = n - 4
    s2 = sse_b / max(dof, 1)
    from scipy.stats import f as f_dist

    crit = sse_b + s2 * float(f_dist.ppf(0.95, 1, max(dof, 1)))
    inside = cand[sse <= crit]
    low = float(min(inside.min(), b)) if len(inside) else b
    high = float(max(inside.max(), b)) if len(inside) else b
    elastic = h <= b
    if elastic.sum() >= 2:
        X = np.column_stack([np.ones(elastic.sum()), h[elastic]])
        c, res, *_ = np.linalg.lstsq(X, F[elastic], rcond=None)
        r = F[elastic] - X @ c
        cov = (r @ r) / max(elastic.sum() - 2, 1) * np.linalg.inv(X.T @ X)
        stderr = float(math.sqrt(cov[1, 1]))
    else:
        stderr = math.nan
    c0, S, D = (float(v) for v in coef)
    return {
        "elastic_limit_depth": float(b),
        "elastic_limit_force": c0 + S * b,
        "elastic_limit_depth_low": low,
        "elastic_limit_depth_high": high,
        "indentation_stiffness": S,
        "indentation_stiffness_stderr": stderr,
        "post_yield_stiffness": S + D,
        "elastic_samples": int(elastic.sum()),
    }


def oliver_pharr(h, F, R, upper: float = 0.5, eps: float = EPSILON_PARABOLOID, min_points: int = 8,
                 min_recovery: float = 0.0) -> dict:
    """Oliver–Pharr analysis of an unloading curve (see the module docstring).

    Parameters
    ----------
    h, F : arrays
        Unloading samples in time order, depth [m], force [N].
    R : float
        Indenter radius [m].
    upper : float
        Fit the samples with F >= upper * F_max.
    min_points : int
        Fewer samples above ``upper * F_max`` mean "not resolved".
    min_recovery : float
        An elastic recovery ``h_max - h_f`` [m] below this is "not resolved"
        (e.g. the resolution of the depth record).

    Returns
    -------
    dict
        ``resolved`` (bool), ``unloading_reason`` (why not, or ""),
        ``unloading_stiffness`` [N/m], ``unloading_exponent`` m [-],
        ``final_depth`` h_f [m], ``contact_depth`` h_c [m],
        ``indentation_modulus_unloading`` [Pa], ``hardness`` [Pa],
        ``unloading_samples``.
    """
    from scipy.optimize import curve_fit

    h = np.asarray(h, float)
    F = np.asarray(F, float)
    nan = {"resolved": False, "unloading_stiffness": math.nan, "unloading_exponent": math.nan,
           "final_depth": math.nan, "contact_depth": math.nan, "indentation_modulus_unloading": math.nan,
           "hardness": math.nan}
    if len(h) == 0:
        return dict(nan, unloading_reason="no unloading samples", unloading_samples=0)
    k = int(np.argmax(F))
    Pmax, hmax = float(F[k]), float(h[k])
    sel = np.zeros(len(h), bool)
    sel[k:] = F[k:] >= upper * Pmax
    # only the first contiguous run from the peak: what comes after a loss of contact is not the unloading curve
    run = np.nonzero(~sel[k:])[0]
    if len(run):
        sel[k + run[0]:] = False
    n = int(sel.sum())
    if n < min_points:
        return dict(nan, unloading_reason=f"{n} samples above {upper:g} P_max (at least {min_points} needed): the "
                    "unloading is too fast for the output interval", unloading_samples=n)
    hs, Fs = h[sel], F[sel]
    recovery = hmax - float(hs.min())
    if recovery <= min_recovery:
        return dict(nan, unloading_reason=f"elastic recovery {recovery:.3g} m is not above the resolution "
                    f"{min_recovery:.3g} m", unloading_samples=n)

    def law(x, alpha, hf, m):
        return alpha * np.clip(x - hf, 0.0, None) ** m

    hf0 = float(hs.min()) - recovery
    try:
        (alpha, hf, m), _ = curve_fit(law, hs, Fs, p0=(Pmax / max(hmax - hf0, 1e-300) ** 1.5, hf0, 1.5),
                                      bounds=([0.0, -np.inf, M_BOUNDS[0]], [np.inf, float(hs.min()), M_BOUNDS[1]]),
                                      maxfev=20000)
    except (RuntimeError, ValueError) as exc:
        return dict(nan, unloading_reason=f"the power-law fit failed ({exc})", unloading_samples=n)
    pred = law(hs, alpha, hf, m)
    r2 = 1.0 - float(((Fs - pred) ** 2).sum() / max(((Fs - Fs.mean()) ** 2).sum(), 1e-300))
    if m > M_BOUNDS[1] - 0.05 or m < M_BOUNDS[0] + 0.05 or r2 < MIN_R2:
        return dict(nan, unloading_reason=f"the unloading curve is not a power law (m = {m:.3g}, R^2 = {r2:.3f}; "
                    f"Oliver-Pharr needs {M_BOUNDS[0]} < m < {M_BOUNDS[1]} and R^2 >= {MIN_R2}): creep or a "
                    "non-elastic recovery", unloading_samples=n, unloading_exponent=float(m))
    Su = m * alpha * (hmax - hf) ** (m - 1.0)
    hc = hmax - eps * Pmax / Su
    A = float(projected_area(hc, R))
    return {
        "resolved": True,
        "unloading_reason": "",
        "unloading_stiffness": float(Su),
        "unloading_exponent": float(m),
        "final_depth": float(hf),
        "contact_depth": float(hc),
        "indentation_modulus_unloading": math.sqrt(math.pi) / (2.0 * math.sqrt(A)) * Su if A > 0 else math.nan,
        "hardness": Pmax / A if A > 0 else math.nan,
        "unloading_samples": n,
    }


def contact_half_width(position, radius, axis_x: float, axis_z: float, R: float, margin: float = 0.0) -> float:
    """Half the width [m] along x of the contact between a cylinder (axis along y at (axis_x, axis_z), radius R)
    and the particles touching it: half the span of their contact points (0 when none touches).

    ``margin`` [m] counts particles within that gap as touching.
    """
    x = np.asarray(position, float)
    r = np.asarray(radius, float)
    dx, dz = x[:, 0] - axis_x, x[:, 2] - axis_z
    dist = np.sqrt(dx * dx + dz * dz)
    touch = dist < R + r + margin
    if not touch.any():
        return 0.0
    cx = axis_x + R * dx[touch] / dist[touch]
    return 0.5 * float(cx.max() - cx.min())


def line_contact(F, a, w, R) -> dict:
    """Hardness ``F / (2 a w)`` [Pa] and plane-strain Hertz modulus ``4 P' R / (pi a^2)`` [Pa], ``P' = F/w``."""
    F, a = np.asarray(F, float), np.asarray(a, float)
    with np.errstate(divide="ignore", invalid="ignore"):
        H = np.where(a > 0, F / (2.0 * a * w), np.nan)
        E = np.where(a > 0, 4.0 * (F / w) * R / (math.pi * a * a), np.nan)
    return {"line_hardness": H, "line_contact_modulus": E}


def curve(h, F, R, loading, unloading, min_recovery: float = 0.0) -> dict:
    """Everything that follows from a load–depth record alone (see the module docstring).

    ``loading`` and ``unloading`` are boolean masks of the samples (the
    unloading mask in time order from the start of unloading).  Returns the
    elastic limit, stiffness, the source's modulus at the elastic limit,
    Tabor's yield, the Mesarovic–Fleck depth and force, the peak, and the
    Oliver–Pharr figures (with ``resolved`` and ``unloading_reason``).
    """
    h, F = np.asarray(h, float), np.asarray(F, float)
    hl, Fl = h[loading], F[loading]
    out = elastic_limit(hl, Fl)
    S, hy = out["indentation_stiffness"], out["elastic_limit_depth"]
    out["indentation_modulus"] = indentation_modulus(S, hy, R)
    out["tabor_yield"] = out["elastic_limit_force"] / float(projected_area(hy, R)) / TABOR
    hmf = mesarovic_fleck_depth(R)
    order = np.argsort(hl)
    out["mesarovic_fleck_depth"] = hmf
    out["mesarovic_fleck_force"] = float(np.interp(hmf, hl[order], Fl[order])) if hl.max() >= hmf else math.nan
    k = int(np.argmax(hl))
    out["max_depth"], out["max_force"] = float(hl[k]), float(Fl[k])
    out.update(oliver_pharr(h[unloading], F[unloading], R, min_recovery=min_recovery))
    return out


def phases(h) -> tuple[np.ndarray, np.ndarray]:
    """Loading and unloading masks of a record in time order: loading up to the first sample at the largest
    depth; unloading from the last sample at the largest depth on (a hold between belongs to neither)."""
    h = np.asarray(h, float)
    top = np.nonzero(h >= h.max() - 1e-12 * max(abs(h.max()), 1e-300))[0]
    idx = np.arange(len(h))
    return (idx <= top[0]) & (h >= 0), idx >= top[-1]


def read_table(path, depth_column=None, force_column=None):
    """(depth [m], force [N]) from a CSV (a header naming the columns) or a LIGGGHTS ``fix print`` file
    ('#' comment lines, whitespace-separated numbers; columns by 0-based index)."""
    import pandas as pd

    from ..errors import InputError

    text = open(path, errors="replace").read()
    lines = [ln for ln in text.splitlines() if ln.strip() and not ln.lstrip().startswith("#")]
    if not lines:
        raise InputError(f"FILE = {str(path)!r}: no data lines")
    first = lines[0].replace(",", " ").split()
    header = not all(_is_number(v) for v in first)
    import io

    if header:
        df = pd.read_csv(io.StringIO("\n".join(lines)), sep=None, engine="python")
        df.columns = [c.strip() for c in df.columns]
        dcol = depth_column or next((c for c in df.columns if c.lower().startswith("depth")), None)
        fcol = force_column or next((c for c in df.columns if c.lower().startswith("force")), None)
        for name, col in (("depth", dcol), ("force", fcol)):
            if col is None or col not in df.columns:
                raise InputError(f"FILE = {str(path)!r}: no {name} column (columns: {', '.join(df.columns)}); "
                                 f"name it with --{name}-column")
        out = []
        for col in (dcol, fcol):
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
    di, fi = int(depth_column or 0), int(force_column or 1)
    if max(di, fi) >= a.shape[1]:
        raise InputError(f"FILE = {str(path)!r}: {a.shape[1]} columns; --depth-column {di}, --force-column {fi} "
                         f"allowed range [0, {a.shape[1] - 1}]")
    return a[:, di], a[:, fi]


def _is_number(v) -> bool:
    try:
        float(v)
        return True
    except ValueError:
        return False
