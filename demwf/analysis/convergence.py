"""Numerical error from refinement: the observed order, Richardson's estimate and Roache's GCI.

For a property ``f`` computed at a knob's setting ``h`` (a time step, a loading speed, a facet angle) and at
``h / r``, ``h / r^2`` (``r`` the refinement ratio, 2 for halving), the discretisation error behaves as
``f(h) = f* + C h^p`` once ``h`` is in the asymptotic range.  From three levels:

* the observed order ``p = ln((f_0 - f_1) / (f_1 - f_2)) / ln r`` (Roache 1998, *Verification and
  Validation in Computational Science and Engineering*, eq. 5.4.8; Celik et al. 2008, J. Fluids Eng. 130,
  078001, the ASME procedure);
* the extrapolated value ``f* = f_2 + (f_2 - f_1) / (r^p - 1)`` (Richardson);
* the error of the value at the setting, ``e_0 = f_0 - f*`` (signed), which this module reports;
* the grid convergence index of the setting, ``GCI_0 = F_s |f_0 - f_1| r^p / (r^p - 1) / |f_0|`` with the
  safety factor ``F_s`` = 1.25 for three levels, 3 for two (Roache).

With two levels the order is not measured: the knob's formal order is assumed, and ``F_s`` = 3.  Levels
that agree to round-off (``ROUNDOFF``) mean the knob does not move the property: its error is 0
(``converged``; e.g. a pair test whose spheres are both driven, where the force is a function of the
overlap alone, at any step).

A difference between levels below the ``noise`` floor (the scatter over replicates or over tiny
perturbations of one specimen, as an absolute value in the property's unit) is not a convergence signal:
no order is fitted and the error is reported as bounded by the noise.  Oscillating or diverging sequences
(``(f_0 - f_1) / (f_1 - f_2) <= 0``, or an order outside ``ORDER_RANGE``) are reported as such, with the
largest difference as the error's size.
"""

from __future__ import annotations

import math

#: the orders accepted as convergence; outside it the sequence is not in its asymptotic range
ORDER_RANGE = (0.25, 6.0)
#: Roache's safety factors: three levels (the order measured), two levels (the order assumed)
SAFETY = {3: 1.25, 2: 3.0}
#: differences below this fraction of the property's magnitude are round-off: the levels agree
ROUNDOFF = 1e-12


def observed_order(f0: float, f1: float, f2: float, ratio: float = 2.0) -> float:
    """The order p of ``f0, f1, f2`` at knob values ``h, h / ratio, h / ratio^2`` (nan when the differences
    change sign or one is zero)."""
    d01, d12 = f0 - f1, f1 - f2
    if d01 == 0 or d12 == 0 or (d01 > 0) != (d12 > 0):
        return math.nan
    return math.log(d01 / d12) / math.log(ratio)


def estimate(values, ratio: float = 2.0, order: float | None = None, noise: float = 0.0) -> dict:
    """The error of ``values[0]`` (the setting) from its refinements ``values[1:]`` (each ``ratio`` finer).

    Parameters
    ----------
    values : sequence of float
        The property at the setting and at one or two refinements, coarse to fine (its unit).
    ratio : float
        The refinement ratio between levels [-].
    order : float, optional
        The knob's formal order, used with two levels (and reported beside the observed one with three).
    noise : float
        The noise floor in the property's unit (0: none known).

    Returns
    -------
    dict
        ``error`` (f_0 - f*, signed, the property's unit), ``rel_error`` (error / |f_0|), ``order`` (the one
        used), ``observed_order``, ``extrapolated`` (f*), ``gci`` (relative), ``levels`` and ``method``: one of
        ``richardson`` (three levels, order observed), ``richardson-assumed`` (two levels, formal order),
        ``converged`` (the levels agree to round-off: error 0), ``noise`` (a difference below the noise
        floor), ``not-asymptotic`` (oscillating, diverging or an order outside ORDER_RANGE: error = the
        largest difference) or ``unavailable`` (a level missing or not finite).
    """
    f = [float(v) for v in values]
    n = len(f)
    out = {"levels": n, "order": math.nan, "observed_order": math.nan, "extrapolated": math.nan,
           "error": math.nan, "rel_error": math.nan, "gci": math.nan, "method": "unavailable"}
    if n < 2 or not all(math.isfinite(v) for v in f):
        return out
    scale = abs(f[0]) if f[0] else math.nan
    diffs = [abs(f[k] - f[k + 1]) for k in range(n - 1)]
    if max(diffs) <= ROUNDOFF * max(abs(v) for v in f):
        out.update(method="converged", error=0.0, rel_error=0.0, gci=0.0, extrapolated=f[-1])
        return out
    if noise > 0 and max(diffs) <= noise:
        out.update(method="noise", error=noise, rel_error=noise / scale)
        return out
    p = math.nan
    if n >= 3:
        p = observed_order(f[0], f[1], f[2], ratio)
        out["observed_order"] = p
        if not (ORDER_RANGE[0] <= p <= ORDER_RANGE[1]):
            big = max(diffs)
            out.update(method="not-asymptotic", error=big, rel_error=big / scale)
            return out
        method, fs = "richardson", SAFETY[3]
    else:
        if order is None:
            return out
        p, method, fs = float(order), "richardson-assumed", SAFETY[2]
    g = ratio**p
    fine, prev = f[min(n, 3) - 1], f[min(n, 3) - 2]
    f_star = fine + (fine - prev) / (g - 1.0)
    err = f[0] - f_star
    out.update(order=p, extrapolated=f_star, error=err, rel_error=err / scale, method=method,
               gci=fs * abs(f[0] - f[1]) * g / (g - 1.0) / scale)
    return out


def combined(errors) -> float:
    """The combined numerical error of independent knobs: the root sum of squares of their errors (nan when
    none is finite)."""
    v = [e * e for e in errors if math.isfinite(e)]
    return math.sqrt(sum(v)) if v else math.nan
