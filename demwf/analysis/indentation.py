"""Cylindrical indentation of a bed: pure functions of a load–depth record (and particle frames).

Conventions: depth ``h`` [m] is how far the indenter's lowest line has moved
below the point of first contact (positive into the bed); force ``F`` [N]
is the indenter's vertical load (positive pushing down on the bed); ``R`` [m]
is the indenter radius, ``w`` [m] its length in contact (the periodic width).

What each function computes, and from which source:

* :func:`elastic_limit` — the end of the elastic part of the loading curve,
  objectively: a continuous two-segment linear fit with a 95 % interval of
  the breakpoint (:func:`.curves.segmented_fit`: segmented regression,
  Muggeo 2003; Hudson 1966).  The slope of the first segment is the loading
  stiffness ``S``.  What is read at the limit (``S``, the modulus, Tabor's
  yield) gets the interval it inherits from the limit's: its range over the
  fits constrained at each breakpoint inside the limit's interval and over
  the fits of smaller windows (:func:`.curves.limit_profile`).
* :func:`window_slope` — the least-squares slope of the loading curve over a fixed depth window; over
  ``INITIAL_WINDOW`` below first contact it is ``initial_stiffness``, which, unlike ``S``, does not move with
  the automatic elastic limit (how loading speeds and contact models are compared,
  docs/reports/indentation.md).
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

from demwf.analysis.curves import limit_profile, segmented_fit, value_range

#: the Mesarovic–Fleck ratio a/R at which plasticity is fully developed
MESAROVIC_FLECK = 0.16
#: Tabor's constraint factor (mean pressure / yield stress) as the source used it
TABOR = 1.07
#: Oliver–Pharr geometry constant of the contact depth (paraboloid of revolution)
EPSILON_PARABOLOID = 0.75
#: the power-law exponent's fit bounds (Oliver & Pharr found 1.2-1.6) and the least acceptable R^2
M_BOUNDS = (1.0, 4.0)
MIN_R2 = 0.98
#: the depth window [m] of ``initial_stiffness``: within the elastic part of the E2/E3 beds (limits 50-240 um)
INITIAL_WINDOW = 1e-4


def window_slope(h, F, lo: float, hi: float) -> float:
    """The least-squares slope [N/m] of ``F`` [N] against ``h`` [m] over ``lo <= h <= hi`` [m] (NaN when the
    record does not reach ``hi`` or holds fewer than 3 samples there)."""
    h, F = np.asarray(h, float), np.asarray(F, float)
    m = (h >= lo) & (h <= hi)
    if m.sum() < 3 or h.max() < hi:
        return math.nan
    return float(np.polyfit(h[m], F[m], 1)[0])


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


def elastic_limit(h, F, fit_to: float = 1.0, min_points: int = 5, R: float | None = None) -> dict:
    """The elastic limit of a loading curve by a continuous two-segment fit (:func:`.curves.segmented_fit`),
    and what is read at it, each with the interval it inherits from the limit's.

    Parameters
    ----------
    h, F : arrays
        Loading samples, depth [m], force [N].
    fit_to : float
        Fit the samples up to this fraction of the largest depth.
    min_points : int
        At least this many samples on each side of the breakpoint.
    R : float, optional
        Indenter radius [m]: also the source's modulus and Tabor's yield at the limit.

    Returns
    -------
    dict
        ``elastic_limit_depth`` [m], ``elastic_limit_force`` [N] (the fitted
        force there), ``elastic_limit_depth_low`` / ``_high`` [m] (95 %
        interval), ``indentation_stiffness`` [N/m] (first slope),
        ``indentation_stiffness_stderr`` [N/m], ``post_yield_stiffness``
        [N/m], ``elastic_samples``, ``elastic_limit_reached`` (False, with NaN
        limit numbers and the slope of one line, when two segments do not fit
        significantly better than one); with ``R``, ``indentation_modulus``
        [Pa] (:func:`indentation_modulus` at the limit) and ``tabor_yield``
        [Pa].  Each of the stiffness, modulus and yield has ``_low`` /
        ``_high``: its range over the fits constrained at each breakpoint
        inside the limit's 95 % interval and over the fits of 0.8 and 0.9 of
        the record (:func:`.curves.limit_profile`; NaN without a limit).  A
        property read at the limit inherits the limit's uncertainty; this
        interval is that uncertainty, beside the replicates' statistical
        one.  ``elastic_limit_stable``: the smaller windows' limits have
        intervals that overlap its.
    """
    o = segmented_fit(h, F, fit_to=fit_to, min_points=min_points)
    out = {"elastic_limit_depth": o["breakpoint"], "elastic_limit_force": o["breakpoint_force"],
           "elastic_limit_depth_low": o["breakpoint_low"], "elastic_limit_depth_high": o["breakpoint_high"],
           "indentation_stiffness": o["slope"], "indentation_stiffness_stderr": o["slope_stderr"],
           "post_yield_stiffness": o["post_slope"], "elastic_samples": o["samples_before"],
           "elastic_limit_reached": o["limit"]}
    laws = {"indentation_stiffness": lambda b, S, f: S}
    if R is not None:
        hy = out["elastic_limit_depth"]
        out["indentation_modulus"] = indentation_modulus(out["indentation_stiffness"], hy, R)
        out["tabor_yield"] = out["elastic_limit_force"] / float(projected_area(hy, R)) / TABOR
        laws.update(indentation_modulus=lambda b, S, f: indentation_modulus(S, b, R),
                    tabor_yield=lambda b, S, f: f / float(projected_area(b, R)) / TABOR)
    prof, out["elastic_limit_stable"] = limit_profile(segmented_fit, h, F, o)
    for name, law in laws.items():
        v = [law(*x) for x in zip(prof["breakpoint"], prof["slope"], prof["force"])]
        out[f"{name}_low"], out[f"{name}_high"] = value_range(v)
    return out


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
    elastic limit, stiffness, the slope over the first ``INITIAL_WINDOW`` of
    depth (``initial_stiffness``), the source's modulus at the elastic limit,
    Tabor's yield, the Mesarovic–Fleck depth and force, the peak, and the
    Oliver–Pharr figures (with ``resolved`` and ``unloading_reason``).
    """
    h, F = np.asarray(h, float), np.asarray(F, float)
    hl, Fl = h[loading], F[loading]
    out = elastic_limit(hl, Fl, R=R)
    hmf = mesarovic_fleck_depth(R)
    order = np.argsort(hl)
    out["mesarovic_fleck_depth"] = hmf
    out["mesarovic_fleck_force"] = float(np.interp(hmf, hl[order], Fl[order])) if hl.max() >= hmf else math.nan
    out["initial_stiffness"] = window_slope(hl, Fl, 0.0, INITIAL_WINDOW)
    # the peak load of the loading part (a spike of either sign after it, or at the deepest sample, is not it)
    out["max_depth"], out["max_force"] = float(hl.max()), float(Fl.max())
    out["force_at_max_depth"] = float(Fl[int(np.argmax(hl))])
    out.update(oliver_pharr(h[unloading], F[unloading], R, min_recovery=min_recovery))
    return out
