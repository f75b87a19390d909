"""Three-point bending of a beam: pure functions of a force–deflection record (and particle frames).

Conventions: deflection ``d`` [m] is how far the indenter has moved down
from the point of first contact (positive downward); ``F`` [N] is the
indenter's vertical load (positive pushing the beam down); ``l`` [m] is the
span between the supports, ``w`` [m] and ``h`` [m] the beam's width (along
the support axes) and height.

What each function computes, and from which source:

* :func:`beam_geometry` — width and height from the particles of the
  central part of the span, two ways: the outer envelope (highest sphere top
  minus lowest sphere bottom; what calipers measure on a specimen, and the
  source's box), and the rectangle with the same second moment of volume
  about the centroid, ``h = sqrt(12 Var(z))`` with ``Var(z)`` the
  volume-weighted variance of the spheres' material (centre spread plus
  ``r^2/5`` per sphere; overlaps neglected) — the section's bending inertia.
  A beam a few spheres deep with rough faces has its envelope well outside
  the material that carries load; both are reported, the formulas use the
  envelope unless told otherwise.
* :func:`support_span` — the span as the distance between the mean contact
  points of the particles touching each support (the contact moves over a
  cylinder as the beam bends); the supports' axis distance when none
  touches.
* :func:`flexural_modulus` — Euler–Bernoulli, a simply supported beam
  under a central load: ``E = l^3 / (4 w h^3) dF/dd`` (the source's formula;
  Timoshenko & Gere, Mechanics of Materials, the mid-span deflection
  ``F l^3 / (48 E I)`` with ``I = w h^3 / 12``).
* :func:`timoshenko_modulus` — the same with the shear deflection
  ``F l / (4 kappa G w h)`` added (Timoshenko beam; G = E / (2 (1 + nu)),
  Cowper's 1966 shear coefficient of a rectangle ``kappa = 10 (1 + nu) /
  (12 + 11 nu)``): ``E = E_flex (1 + 2 (1 + nu) h^2 / (kappa l^2))``.  For a
  beam a few particles deep the correction is tens of per cent.
* :func:`flexural_stress` — the outer-fibre stress ``3 l F / (2 w h^2)``;
  at the first load drop it is the flexural yield stress (the source's
  definition).
* :func:`load_drops` — every load drop of the loading curve: a fall of the
  force below its running maximum by more than a threshold, the larger of
  ``min_drop`` times the peak force and ``n_sigma`` times the sample noise
  (the median absolute deviation of the first differences, which a smooth
  trend does not inflate); the drop ends at the lowest force before the
  curve climbs back by the threshold.
* :func:`opened_contacts` — the contacts of a reference frame that have
  separated (centre distance above the sum of radii) in a later frame, with
  the first frame that shows them open, their midpoint and the side of the
  beam (below the mid-height: tensile; above: compressive).
* :func:`nonaffine_displacement` and :func:`rearrangements` — where
  spheres rearrange without any contact opening (frictionless cohesive
  spheres slide past each other in contact): Falk & Langer's (1998)
  non-affine displacement, ``D2_min`` of each sphere, the residual of the
  best affine map ``J`` of its neighbours' separations (neighbours: the
  spheres within ``r_i + r_j + margin`` in the reference frame),
  ``D2_min = min_J sum_j |d_ij(t) - J d_ij(0)|^2 / n_i``; a sphere has
  rearranged once ``sqrt(D2_min)`` exceeds ``threshold`` times the mean
  radius.  An elastic beam deforms nearly affinely at this scale; a sphere
  sliding past a neighbour moves by a fraction of its radius.
* :func:`drop_mechanisms` — where the indenter's travel goes during each
  load drop.  The travel ``d`` is the sum of three parts, each measured:
  the beam's own mid-span deflection (bending and shear of the span), the
  sink of the beam into its supports (the lowest spheres over the supports
  moving down, the mean of both), and the local indentation under the
  indenter (the rest: the spheres under the tool compressed or pushed
  aside).  Across a drop (from the last sample before the force falls
  half-way to its lowest point) an elastic part gives back what it held,
  as the force falls; the part that yields grows.  A drop is named by the
  part that took up more than ``share`` of the travel across it:
  ``"bending"`` when it is the span's deflection (the span gives way, as a
  crack would make it), ``"supports"`` or ``"indenter"`` when it is a local
  part while the span's deflection fell (local crushing at a tool: the
  span springs back with the force); ``"unresolved"`` when none is, or
  when the drop spans fewer than ``min_samples`` samples (a drop faster
  than the sampling: the span's spring-back lags the force).
* :func:`residual_deflection` — the deflection at which the force on the
  way back up first falls to ``threshold`` times the peak force.
* :func:`conventional_stress` — ISO 178's flexural stress at the
  conventional deflection, for a beam that neither breaks nor gives way
  within the test: the standard's conventional deflection is ``1.5 h`` on
  its standard span ``l = 16 h``, an outer-fibre strain ``6 h s / l^2`` of
  ``9/256 = 3.5 %``; on a beam of other proportions (E4: ``l = 3.5 h``,
  where ``1.5 h`` is 15 um) the stress is taken at that strain, the
  standard's definition carried over by strain rather than by deflection.
  Beside it ``flexural_strength``, ISO 178's flexural strength: the stress
  at the largest force of the loading (a test that ends with the force
  still rising reports the stress at its end: ``strength_in_test`` false).
"""

from __future__ import annotations

import math

import numpy as np

from demwf.analysis.curves import limit_profile, toe_segmented_fit, value_range
from demwf.physics.contacts import contacts, separation


def shear_coefficient(poisson: float) -> float:
    """Cowper's (1966) shear coefficient of a rectangular section, ``10 (1 + nu) / (12 + 11 nu)`` [-]."""
    return 10.0 * (1.0 + poisson) / (12.0 + 11.0 * poisson)


def flexural_modulus(S, l, w, h) -> float:
    """Euler–Bernoulli flexural modulus ``l^3 S / (4 w h^3)`` [Pa] from the stiffness ``S`` [N/m]."""
    return l**3 * S / (4.0 * w * h**3)


def timoshenko_modulus(S, l, w, h, poisson: float = 0.25) -> float:
    """Flexural modulus [Pa] with the shear deflection of a Timoshenko beam (see the module docstring)."""
    k = shear_coefficient(poisson)
    return flexural_modulus(S, l, w, h) * (1.0 + 2.0 * (1.0 + poisson) * h * h / (k * l * l))


def flexural_stress(F, l, w, h):
    """Outer-fibre stress ``3 l F / (2 w h^2)`` [Pa] of a central load ``F`` [N]."""
    return 3.0 * l * np.asarray(F, float) / (2.0 * w * h * h)


def beam_geometry(position, radius, x_mid: float, span: float, central: float = 0.5) -> dict:
    """Width (along y) and height (along z) [m] of a beam from its particles (see the module docstring).

    Parameters
    ----------
    position : (N, 3) array
        Particle centres [m].
    radius : (N,) array
        Particle radii [m].
    x_mid : float
        x of mid-span [m].
    span : float
        Span [m]; the particles within ``central * span / 2`` of mid-span count.

    Returns
    -------
    dict
        ``beam_width``, ``beam_height`` (outer envelope) [m],
        ``beam_width_second_moment``, ``beam_height_second_moment`` (the
        rectangle with the same second moment of volume) [m],
        ``beam_bottom``, ``beam_top`` (envelope) [m].
    """
    x = np.asarray(position, float)
    r = np.asarray(radius, float)
    keep = np.abs(x[:, 0] - x_mid) <= 0.5 * central * span
    if keep.sum() < 2:
        raise ValueError(f"beam_geometry: {int(keep.sum())} particles within {0.5 * central * span:.3g} m of "
                         "mid-span; at least 2 are needed")
    x, r = x[keep], r[keep]
    v = r**3

    def second_moment(c):
        m = float((v * c).sum() / v.sum())
        return math.sqrt(12.0 * float((v * ((c - m) ** 2 + 0.2 * r * r)).sum() / v.sum()))

    top, bottom = float((x[:, 2] + r).max()), float((x[:, 2] - r).min())
    return {"beam_width": float((x[:, 1] + r).max() - (x[:, 1] - r).min()), "beam_height": top - bottom,
            "beam_width_second_moment": second_moment(x[:, 1]), "beam_height_second_moment": second_moment(x[:, 2]),
            "beam_bottom": bottom, "beam_top": top}


def support_span(position, radius, supports, margin: float = 0.0) -> float:
    """Span [m]: the x distance between the mean contact points on two cylindrical supports.

    ``supports`` is ``[(axis_x, axis_z, R), (axis_x, axis_z, R)]`` [m] (axes
    along y); a particle within ``margin`` [m] of a support touches it.  A
    support that no particle touches contributes its axis x.
    """
    x = np.asarray(position, float)
    r = np.asarray(radius, float)
    cx = []
    for ax, az, R in supports:
        dx, dz = x[:, 0] - ax, x[:, 2] - az
        dist = np.sqrt(dx * dx + dz * dz)
        touch = dist < R + r + margin
        cx.append(float(np.mean(ax + R * dx[touch] / dist[touch])) if touch.any() else float(ax))
    return abs(cx[1] - cx[0])


def noise_level(F) -> float:
    """Sample noise [N] of a curve: 1.4826 MAD of the first differences / sqrt(2) (a trend does not count)."""
    d = np.diff(np.asarray(F, float))
    if len(d) < 2:
        return 0.0
    return float(1.4826 * np.median(np.abs(d - np.median(d))) / math.sqrt(2.0))


def _line_at(d, F, lo, hi, at) -> float:
    """A least-squares line through samples ``lo:hi`` evaluated at sample ``at`` (the sample itself if < 3)."""
    lo, hi = max(lo, 0), min(hi, len(F))
    if hi - lo < 3 or np.ptp(d[lo:hi]) == 0:
        return float(F[at])
    c = np.polyfit(d[lo:hi], F[lo:hi], 1)
    return float(np.polyval(c, d[at]))


def load_drops(d, F, min_drop: float = 0.05, n_sigma: float = 8.0, window: int = 20) -> dict:
    """Load drops of a loading curve (samples in time order; see the module docstring).

    Parameters
    ----------
    d, F : arrays
        Deflection [m] and force [N] in time order (loading only).
    min_drop : float
        The smallest drop that counts, as a fraction of the peak force.
    n_sigma : float
        ... and at least this many times the sample noise.
    window : int
        The forces before and after a drop are read from straight lines
        fitted to this many samples before its maximum and after its lowest
        point (a single sample there carries the noise's extremes).

    Returns
    -------
    dict
        ``threshold`` [N], ``noise`` [N], and ``drops``: a list of dicts
        ``deflection`` / ``force_before`` (the last sample before the
        force falls half-way), ``deflection_after`` / ``force_after`` (at its lowest point),
        ``index_before`` / ``index_after`` (samples).
    """
    d, F = np.asarray(d, float), np.asarray(F, float)
    noise = noise_level(F)
    thr = max(min_drop * float(np.max(F)) if len(F) else 0.0, n_sigma * noise)
    drops = []
    i, n = 0, len(F)
    ipk = 0
    while i < n:
        if F[i] > F[ipk]:
            ipk = i
        elif F[ipk] - F[i] > thr:
            # the drop: follow it to its lowest point before the force climbs back by the threshold
            imin = i
            j = i + 1
            while j < n and F[j] < F[imin] + thr:
                if F[j] < F[imin]:
                    imin = j
                j += 1
            # where it falls: the last sample above half-way between the lines before and after (the running
            # maximum itself sits early by the noise)
            start = drops[-1]["index_after"] if drops else 0
            after = _line_at(d, F, imin, imin + window, imin)
            half = 0.5 * (_line_at(d, F, max(start, ipk - window), ipk + 1, ipk) + after)
            s = ipk + int(np.argmax(F[ipk + 1:imin + 1] < half))
            drops.append({"deflection": float(d[s]), "force_before": _line_at(d, F, max(start, s - window), s + 1, s),
                          "deflection_after": float(d[imin]), "force_after": after,
                          "index_before": int(s), "index_after": int(imin)})
            ipk = i = imin
        i += 1
    return {"threshold": thr, "noise": noise, "drops": drops}


def residual_deflection(d, F, threshold: float = 0.01) -> float:
    """Deflection [m] where the force on the way back (samples in time order from the largest deflection)
    first falls to ``threshold`` of the peak force, interpolated; NaN when it never does."""
    d, F = np.asarray(d, float), np.asarray(F, float)
    if not len(F):
        return math.nan
    lim = threshold * float(np.max(np.abs(F)))
    below = np.nonzero(F <= lim)[0]
    if not len(below):
        return math.nan
    k = int(below[0])
    if k == 0:
        return float(d[0])
    f0, f1 = F[k - 1], F[k]
    t = (f0 - lim) / (f0 - f1) if f0 != f1 else 1.0
    return float(d[k - 1] + t * (d[k] - d[k - 1]))


#: the parts of the indenter's travel (:func:`drop_mechanisms`), in the order of their arrays
MECHANISMS = ("bending", "supports", "indenter")


def travel_parts(d, beam, sink) -> dict:
    """The indenter's travel ``d`` [m] split into :data:`MECHANISMS`: the span's deflection ``beam``, the sink
    ``sink`` into the supports and the rest, the local indentation under the indenter [m] (arrays alike)."""
    d, beam, sink = (np.asarray(a, float) for a in (d, beam, sink))
    return dict(zip(MECHANISMS, (beam, sink, d - beam - sink)))


def drop_mechanisms(d, beam, sink, F, share: float = 0.5, min_samples: int = 3, min_drop: float = 0.05,
                    n_sigma: float = 8.0) -> list[dict]:
    """Every load drop of a loading record with the part of the indenter's travel that took it up.

    Parameters
    ----------
    d : array
        The indenter's travel [m] from first contact (time order, loading only).
    beam : array
        The beam's own mid-span deflection [m] (mid-span bottom less the supports' bottom spheres).
    sink : array
        How far the beam's lowest spheres over the supports have moved down [m] (into the supports).
    F : array
        Indenter force [N].
    share : float
        The fraction of the travel across a drop that names its part (see the module docstring).
    min_samples : int
        Drops spanning fewer samples are ``"unresolved"``.
    min_drop, n_sigma : float
        The drop detector's thresholds (:func:`load_drops`, on ``d`` and ``F``).

    Returns
    -------
    list of dict
        Per drop: ``index`` / ``index_after`` (its first and lowest samples), ``deflection`` (travel [m] where
        it starts), ``force_before`` / ``force_after`` [N], ``travel``, ``bending``, ``supports``,
        ``indenter``: the increments [m] of the travel and of its three parts across the drop
        (``indenter = travel - bending - supports``), and ``mechanism``: one of :data:`MECHANISMS` or
        ``"unresolved"``.
    """
    d = np.asarray(d, float)
    split = travel_parts(d, beam, sink)
    out = []
    for x in load_drops(d, F, min_drop=min_drop, n_sigma=n_sigma)["drops"]:
        a, b = x["index_before"], x["index_after"]
        travel = float(d[b] - d[a])
        parts = {m: float(v[b] - v[a]) for m, v in split.items()}
        name = "unresolved"
        if b - a >= min_samples and travel > 0:
            big = max(parts, key=parts.get)
            if parts[big] > share * travel and (big == "bending" or parts["bending"] < 0):
                name = big
        out.append({"index": int(a), "index_after": int(b), "deflection": x["deflection"],
                    "force_before": x["force_before"], "force_after": x["force_after"], "travel": travel, **parts,
                    "mechanism": name})
    return out


def opened_contacts(reference, frames, radius, z_mid: float, period_y: float | None = None) -> dict:
    """The contacts of ``reference`` that open in later ``frames`` (see the module docstring).

    Parameters
    ----------
    reference : (N, 3) array
        Particle centres [m] of the reference frame (rows in a fixed particle order).
    frames : iterable of (time [s], (N, 3) array)
        Later frames, rows in the same order.
    radius : (N,) array
        Radii [m].
    z_mid : float
        The beam's mid-height [m]: contacts below it are on the tensile side.
    period_y : float, optional
        The period [m] of a beam periodic along y (minimum-image distances).

    Returns
    -------
    dict
        ``pairs`` (K, 2) row indices, ``time`` (K,) [s] of the first frame
        showing each open, ``position`` (K, 3) [m] midpoint then, ``side``
        (K,) "tensile" | "compressive", ``reference_contacts`` (count).
    """
    r = np.asarray(radius, float)
    pairs = contacts(reference, r, period_y=period_y)
    t_open = np.full(len(pairs), np.nan)
    where = np.full((len(pairs), 3), np.nan)
    for t, x in frames:
        x = np.asarray(x, float)
        xi = x[pairs[:, 0]]
        d = separation(xi, x[pairs[:, 1]], period_y)
        sep = np.linalg.norm(d, axis=1) > r[pairs[:, 0]] + r[pairs[:, 1]]
        new = sep & np.isnan(t_open)
        t_open[new] = t
        where[new] = xi[new] + 0.5 * d[new]
    opened = ~np.isnan(t_open)
    order = np.argsort(t_open[opened], kind="stable")
    pos = where[opened][order]
    return {"pairs": pairs[opened][order], "time": t_open[opened][order], "position": pos,
            "side": np.where(pos[:, 2] < z_mid, "tensile", "compressive") if len(pos) else np.array([], str),
            "reference_contacts": int(len(pairs))}


def nonaffine_displacement(reference, current, radius, margin: float | None = None,
                           period_y: float | None = None) -> np.ndarray:
    """``sqrt(D2_min)`` [m] of every sphere between two frames (see the module docstring; NaN for a sphere
    with fewer than 3 neighbours).

    Parameters
    ----------
    reference, current : (N, 3) arrays
        Centres [m] of the same spheres in the same row order.
    radius : (N,) array
        Radii [m].
    margin : float, optional
        Neighbour margin [m] beyond touching (default half the mean radius).
    period_y : float, optional
        Period [m] along y of a periodic beam.
    """
    x0, x1, r = (np.asarray(a, float) for a in (reference, current, radius))
    margin = 0.5 * float(r.mean()) if margin is None else margin
    pairs = contacts(x0, r, margin, period_y)
    n = len(x0)
    i = np.concatenate([pairs[:, 0], pairs[:, 1]])
    j = np.concatenate([pairs[:, 1], pairs[:, 0]])
    d0 = separation(x0[i], x0[j], period_y)
    d1 = separation(x1[i], x1[j], period_y)
    X = np.zeros((n, 3, 3))
    Y = np.zeros((n, 3, 3))
    np.add.at(X, i, d1[:, :, None] * d0[:, None, :])
    np.add.at(Y, i, d0[:, :, None] * d0[:, None, :])
    count = np.bincount(i, minlength=n)
    ok = (count >= 3) & (np.abs(np.linalg.det(Y)) > 1e-12 * np.einsum("nii->n", Y) ** 3)
    J = np.zeros((n, 3, 3))
    J[ok] = X[ok] @ np.linalg.inv(Y[ok])
    res = d1 - np.einsum("kab,kb->ka", J[i], d0)
    D2 = np.bincount(i, weights=np.sum(res * res, axis=1), minlength=n) / np.maximum(count, 1)
    return np.where(ok, np.sqrt(D2), np.nan)


def rearrangements(reference, frames, radius, z_mid: float, threshold: float = 0.05,
                   period_y: float | None = None, among=None) -> dict:
    """The spheres that rearrange in later ``frames`` (``sqrt(D2_min)`` against ``reference`` above
    ``threshold`` times the mean radius), in the layout of :func:`opened_contacts` (``time`` of the first
    frame showing each, ``position`` there, ``side`` below / above ``z_mid``), so :func:`failure_start`
    reads both; plus ``largest`` (per frame, the largest ``sqrt(D2_min)`` [m]).  ``among`` (N,) bool: only
    these spheres count (e.g. not the rattlers, whose few neighbours fix no affine map)."""
    r = np.asarray(radius, float)
    limit = threshold * float(r.mean())
    t_first = np.full(len(r), np.nan)
    where = np.full((len(r), 3), np.nan)
    largest = []
    for t, x in frames:
        x = np.asarray(x, float)
        D = nonaffine_displacement(reference, x, r, period_y=period_y)
        if among is not None:
            D = np.where(among, D, np.nan)
        largest.append(float(np.nanmax(D)) if np.isfinite(D).any() else math.nan)
        new = (D > limit) & np.isnan(t_first)
        t_first[new] = t
        where[new] = x[new]
    hit = ~np.isnan(t_first)
    order = np.argsort(t_first[hit], kind="stable")
    pos = where[hit][order]
    return {"particles": np.nonzero(hit)[0][order], "time": t_first[hit][order], "position": pos,
            "side": np.where(pos[:, 2] < z_mid, "tensile", "compressive") if len(pos) else np.array([], str),
            "largest": np.array(largest)}


def failure_start(opened: dict, x_mid: float, majority: float = 0.6) -> dict:
    """Where failure starts: the side holding at least ``majority`` of the contacts that opened in the first
    frame with any opening ("tensile", "compressive", or "both"), and their mean distance from mid-span [m]."""
    t = opened["time"]
    if not len(t):
        return {"failure_side": "none", "failure_time": math.nan, "failure_x": math.nan, "first_opened": 0}
    first = t == t[0]
    side = opened["side"][first]
    tens = float(np.mean(side == "tensile"))
    label = "tensile" if tens >= majority else "compressive" if tens <= 1.0 - majority else "both"
    return {"failure_side": label, "failure_time": float(t[0]),
            "failure_x": float(np.mean(opened["position"][first, 0]) - x_mid), "first_opened": int(first.sum())}


#: flexural strains of the chord modulus (ISO 178: 0.05 % and 0.25 %)
CHORD_STRAINS = (0.0005, 0.0025)


def chord_modulus(d, F, l, w, h, strains=CHORD_STRAINS) -> float:
    """The chord flexural modulus [Pa] of ISO 178: ``l^3/(4 w h^3)`` times the slope of a line fitted to the
    loading samples whose outer-fibre strain ``6 h d / l^2`` lies between ``strains`` (deflection ``d`` [m]
    counted from the first contact, force ``F`` [N], span ``l``, width ``w``, height ``h`` [m]).  Needs no
    elastic-part detection: NaN when fewer than 3 samples fall in the range, and NaN when the fitted slope is
    not positive (the force falls across the window: the beam gave way inside it, and no modulus is there)."""
    d, F = np.asarray(d, float), np.asarray(F, float)
    lo, hi = (e * l * l / (6.0 * h) for e in strains)
    sel = (d >= lo) & (d <= hi)
    if sel.sum() < 3:
        return math.nan
    slope = np.polyfit(d[sel], F[sel], 1)[0]
    return float(flexural_modulus(slope, l, w, h)) if slope > 0 else math.nan


#: ISO 178's conventional deflection 1.5 h on its standard span 16 h, as an outer-fibre strain: 6 * 1.5 / 16^2
CONVENTIONAL_STRAIN = 9.0 / 256.0


def conventional_stress(d, F, l, w, h, strain: float = CONVENTIONAL_STRAIN) -> float:
    """The flexural stress [Pa] at the outer-fibre strain ``strain`` [-] (ISO 178's conventional deflection
    by default, see the module docstring): ``3 l F / (2 w h^2)`` with ``F`` [N] interpolated in the loading
    samples at the deflection ``strain l^2 / (6 h)`` (``d`` [m] from the first contact, increasing in time;
    span ``l``, width ``w``, height ``h`` [m]).  NaN when the loading ends before it."""
    d, F = np.asarray(d, float), np.asarray(F, float)
    at = strain * l * l / (6.0 * h)
    past = np.nonzero(d >= at)[0]
    if len(past) == 0 or past[0] == 0:
        return math.nan
    k = past[0]
    Fk = F[k - 1] + (F[k] - F[k - 1]) * (at - d[k - 1]) / (d[k] - d[k - 1])
    return float(flexural_stress(Fk, l, w, h))


def rupture(F, loading, fall: float = 0.1, recover: float = 0.5) -> int | None:
    """The sample at which a beam ruptured, or None: the first loading sample after the peak force below ``fall``
    of it, provided the force never again rises above ``recover`` of the peak while loading.  ISO 178 ends the
    test at rupture; the fits then end there too, instead of spanning the debris that follows (a bonded beam
    breaks in two at its first crack: docs/reports/bending.md).  ``F`` [N], ``loading`` a boolean mask."""
    F = np.asarray(F, float)
    k = np.nonzero(loading)[0]
    if len(k) < 2:
        return None
    ip = int(np.argmax(F[k]))
    peak = F[k[ip]]
    after = k[ip + 1:]
    low = np.nonzero(F[after] < fall * peak)[0]
    if not (peak > 0 and len(low)):
        return None
    cut = int(after[low[0]])
    return cut if not (F[after[after > cut]] > recover * peak).any() else None


def curve(d, F, l, w, h, loading, unloading, poisson: float = 0.25, min_drop: float = 0.05,
          n_sigma: float = 8.0) -> dict:
    """Everything that follows from a force–deflection record alone (see the module docstring).

    ``loading`` and ``unloading`` are boolean masks of the samples (time
    order).  The loading curve is fitted with a toe, an elastic part and the
    part beyond the elastic limit (:func:`.curves.toe_segmented_fit`; no toe
    unless it is significant); deflections are then counted from the
    corrected zero (the elastic line at zero force, ``toe_deflection`` from
    the first contact), as flexural tests do (ASTM D790).  Returns the
    stiffness and the elastic limit, the Euler–Bernoulli and Timoshenko
    moduli, the stress at the elastic limit, the load drops after the toe,
    the first drop and the flexural yield stress there (NaN with
    ``first_drop_reason`` when no drop is found; ``first_drop_deflection``
    from the corrected zero, ``first_drop_deflection_contact`` from the
    first contact, which does not depend on the fitted toe), ISO 178's flexural strength (the stress at the
    largest force; ``strength_in_test`` false when the force still rises at the end of the loading) and its
    stress at the conventional deflection (:func:`conventional_stress`; ``conventional_deflection`` [m] from the
    first contact, NaN when the loading stops short of it), the chord modulus of ISO
    178 (:func:`chord_modulus`, from the first contact; ``chord_window_complete`` false when the
    loading before the first drop ends below the window's upper strain: the chord then holds samples
    from after the drop), the peak force and
    the residual deflection.
    """
    d, F = np.asarray(d, float), np.asarray(F, float)
    dl, Fl = d[loading], F[loading]
    fit, fit_x, fit_y = toe_segmented_fit(dl, Fl), dl, Fl
    # the elastic part ends at the first load drop at the latest: fit again up to it
    dr = load_drops(dl[dl >= fit["toe_end"]], Fl[dl >= fit["toe_end"]], min_drop=min_drop, n_sigma=n_sigma)
    if dr["drops"]:
        upto = dl <= dr["drops"][0]["deflection"]
        try:
            fit, fit_x, fit_y = toe_segmented_fit(dl[upto], Fl[upto]), dl[upto], Fl[upto]
        except ValueError:
            pass  # too few samples before the first drop: keep the fit of the whole curve
    S, x0 = fit["slope"], fit["zero_offset"]
    out = {"flexural_stiffness": S, "flexural_stiffness_stderr": fit["slope_stderr"], "toe": fit["toe"],
           "elastic_limit_reached": fit["limit"],
           "toe_deflection": x0, "toe_end": fit["toe_end"] - x0,
           "elastic_limit_deflection": fit["breakpoint"] - x0,
           "elastic_limit_deflection_low": fit["breakpoint_low"] - x0,
           "elastic_limit_deflection_high": fit["breakpoint_high"] - x0, "elastic_limit_force": fit["breakpoint_force"],
           "post_yield_stiffness": fit["post_slope"],
           "flexural_modulus": flexural_modulus(S, l, w, h),
           "flexural_modulus_timoshenko": timoshenko_modulus(S, l, w, h, poisson),
           "elastic_limit_stress": float(flexural_stress(fit["breakpoint_force"], l, w, h))}
    # what is read at the elastic limit inherits its interval: the range over the fits constrained at each
    # breakpoint inside the limit's 95 % interval (NaN without a limit)
    prof, out["elastic_limit_stable"] = limit_profile(toe_segmented_fit, fit_x, fit_y, fit)
    for name, v in (("flexural_stiffness", prof["slope"]), ("flexural_modulus", flexural_modulus(prof["slope"], l, w, h)),
                    ("elastic_limit_stress", flexural_stress(prof["force"], l, w, h))):
        out[f"{name}_low"], out[f"{name}_high"] = value_range(v)
    after = dl >= fit["toe_end"]
    dr = load_drops(dl[after] - x0, Fl[after], min_drop=min_drop, n_sigma=n_sigma)
    drops = [{k: v for k, v in x.items() if not k.startswith("index")} for x in dr["drops"]]
    out["load_drops"] = drops
    out["n_load_drops"] = len(drops)
    out["drop_threshold"] = dr["threshold"]
    if drops:
        out.update(first_drop_deflection=drops[0]["deflection"],
                   first_drop_deflection_contact=drops[0]["deflection"] + x0, first_drop_force=drops[0]["force_before"],
                   flexural_yield=float(flexural_stress(drops[0]["force_before"], l, w, h)), first_drop_reason="")
    else:
        out.update(first_drop_deflection=math.nan, first_drop_deflection_contact=math.nan, first_drop_force=math.nan,
                   flexural_yield=math.nan,
                   first_drop_reason=f"no load drop above {dr['threshold']:.3g} N in the loading curve")
    out["flexural_modulus_chord"] = chord_modulus(dl, Fl, l, w, h)
    # ... whose window a beam may not reach before it gives way: then the chord holds what follows the drop
    end = int(np.nonzero(after)[0][dr["drops"][0]["index_before"]]) + 1 if drops else len(dl)
    out["chord_window_complete"] = bool(end and dl[:end].max() >= CHORD_STRAINS[1] * l * l / (6.0 * h))
    k = int(np.argmax(Fl))
    out["max_force"], out["max_force_deflection"] = float(Fl[k]), float(dl[k] - x0)
    out["max_deflection"] = float(dl.max() - x0)
    out["flexural_strength"] = float(flexural_stress(Fl[k], l, w, h))
    out["strength_in_test"] = bool(k < len(Fl) - max(3, len(Fl) // 50))  # the peak before the last 2 %
    out["flexural_stress_conventional"] = conventional_stress(dl, Fl, l, w, h)
    out["conventional_deflection"] = CONVENTIONAL_STRAIN * l * l / (6.0 * h)
    out["residual_deflection"] = residual_deflection(d[unloading], F[unloading]) - x0
    return out
