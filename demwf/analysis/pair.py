"""Analyses of two-particle results (E5 tensile, E6 shear): pure functions of a Result.

Conventions: the probes ``lower`` and ``upper`` are particles 1 and 2; the
normal ``n`` points from lower to upper; the overlap is
``d = r1 + r2 - |x2 - x1|``.  The force on the upper particle along ``n`` is
positive when repulsive, so the tensile (attractive) force is ``-F.n``.
"""

from __future__ import annotations

import math

import numpy as np

from .. import analytic


def geometry(result) -> dict[str, np.ndarray]:
    """Overlap d [m], unit normal n, normal force on the upper particle F_n [N],
    tangential force vector F_t [N] and approach speed v_n [m/s] per sample."""
    lo, up = result.probe("lower"), result.probe("upper")
    r1, r2 = result.particles["radius"][:2]
    dx = up["position"] - lo["position"]
    dist = np.linalg.norm(dx, axis=1)
    n = dx / dist[:, None]
    F = up["force"]
    Fn = np.einsum("ij,ij->i", F, n)
    Ft = F - Fn[:, None] * n
    vrel = up["velocity"] - lo["velocity"]
    vn_approach = -np.einsum("ij,ij->i", vrel, n)
    return {"d": r1 + r2 - dist, "n": n, "Fn": Fn, "Ft": Ft, "vn": vn_approach, "dist": dist}


def pair_law_of(result) -> tuple[analytic.PairLaw, float, float]:
    sc = result.scene
    m = sc.materials[0]
    r1, r2 = result.particles["radius"][:2]
    gamma = sc.interactions.cohesion_energy_density[0][0]
    law = analytic.PairLaw(r1, r2, m.E, m.poisson, m.E, m.poisson, gamma, sc.contact.cohesion)
    # both particles are driven by fix move, none frozen: m* = m1 m2 / (m1 + m2)
    m1, m2 = result.particles["mass"][:2]
    e = result.substitutions.get("restitution", {}).get("used", sc.interactions.restitution[0][0])
    return law, analytic.effective_mass(m1, m2), e


def tensile(result, l_bridge: float, A_bridge: float) -> dict:
    """Pull-off force, equilibrium overlap, stiffnesses and bridge properties of E5.

    Parameters
    ----------
    result : Result
        A ``pair-tensile`` result.
    l_bridge : float
        Bridge length [m] (source default r/10).
    A_bridge : float
        Bridge cross-section [m^2] (source default pi (r/2)^2).

    Returns
    -------
    dict
        ``pull_off_force`` [N] (largest attractive force), ``pull_off_overlap``
        [m], ``equilibrium_overlap`` [m] (zero crossing of the force, linear
        interpolation), ``tangent_stiffness`` [N/m] (dF/dd at equilibrium,
        quadratic fit of the samples within 5 % of it), ``secant_stiffness``
        [N/m] (pull-off force over the overlap change from equilibrium to
        pull-off), ``bridge_modulus`` = tangent stiffness l/A [Pa],
        ``bridge_modulus_secant`` [Pa], ``bridge_strength`` = F_max/A [Pa];
        and the analytic values with relative errors under ``analytic_*``
        and ``*_rel_error``, plus ``force_law_max_rel_error``: the largest
        relative deviation of any attached sample from the analytic force law
        with LIGGGHTS' normal damping at the recorded speed.
    """
    g = geometry(result)
    d, Fn = g["d"], g["Fn"]
    att = d > 0
    if att.sum() < 5:
        raise ValueError("fewer than 5 samples in contact: nothing to analyse")
    da, Fa = d[att], Fn[att]
    k = int(np.argmin(Fa))
    pull_off = float(-Fa[k])
    # zero crossing: samples ordered by time = decreasing overlap
    sign = np.nonzero((Fa[:-1] > 0) & (Fa[1:] <= 0))[0]
    if len(sign):
        i = sign[0]
        deq = float(da[i] - Fa[i] * (da[i + 1] - da[i]) / (Fa[i + 1] - Fa[i]))
    else:
        deq = math.nan
    win = np.abs(da - deq) < 0.05 * deq
    if win.sum() >= 3:
        c = np.polyfit(da[win] - deq, Fa[win], 2)
        kt = float(c[1])
    else:
        kt = math.nan
    ks = pull_off / (deq - da[k])
    law, ms, e = pair_law_of(result)
    F_an = law.force(da, vn=g["vn"][att], ms=ms, e=e)
    scale = max(abs(law.pull_off()[1]), 1e-300)
    ok = np.abs(F_an) > 1e-6 * scale
    rel = np.abs(Fa[ok] - F_an[ok]) / np.abs(F_an[ok])
    an = law.summary()
    out = {
        "pull_off_force": pull_off,
        "pull_off_overlap": float(da[k]),
        "equilibrium_overlap": deq,
        "tangent_stiffness": kt,
        "secant_stiffness": float(ks),
        "bridge_modulus": kt * l_bridge / A_bridge,
        "bridge_modulus_secant": float(ks) * l_bridge / A_bridge,
        "bridge_strength": pull_off / A_bridge,
        "l_bridge": l_bridge,
        "A_bridge": A_bridge,
        "force_law_max_rel_error": float(rel.max()) if rel.size else math.nan,
        "attached_samples": int(att.sum()),
    }
    for key in ("pull_off_force", "equilibrium_overlap", "tangent_stiffness", "secant_stiffness"):
        out[f"analytic_{key}"] = an[key]
        out[f"{key}_rel_error"] = (out[key] - an[key]) / an[key]
    return out


def shear(result, l_bridge: float, A_bridge: float, stage: int = 1) -> dict:
    """Tangential stiffness, plateau force and bridge shear properties of E6.

    The shear force is the tangential part of the force on the upper particle
    along -x (it resists the +x motion); the displacement is the upper
    particle's x relative to its position at the start of ``stage``.

    Returns
    -------
    dict
        ``tangential_stiffness`` [N/m]: slope of a line through the samples
        whose shear force lies between 5 % and 60 % of the plateau;
        ``shear_plateau_force`` [N]: median shear force over the last 30 % of
        the stage; ``coulomb_limit`` [N]: mu times the normal force LIGGGHTS'
        Coulomb cap uses (Hertz + normal damping, without cohesion, since
        ``tangential_reduce`` is off), averaged over the same samples;
        ``bridge_shear_modulus`` = k_t l/A [Pa]; ``shear_strength`` =
        plateau/A [Pa]; the analytic no-slip stiffness 8 G* sqrt(R* d) at the
        held overlap and the relative errors.
    """
    g = geometry(result)
    sel = result.stage == stage
    if sel.sum() < 5:
        raise ValueError(f"stage {stage} holds fewer than 5 samples")
    up = result.probe("upper")
    x = up["position"][sel, 0] - up["position"][sel, 0][0]
    Fs = -g["Ft"][sel, 0]
    n_tail = max(3, int(0.3 * sel.sum()))
    plateau = float(np.median(Fs[-n_tail:]))
    lin = (Fs > 0.05 * plateau) & (Fs < 0.6 * plateau) & (x > 0)
    if lin.sum() >= 2:
        kt = float(np.polyfit(x[lin], Fs[lin], 1)[0])
    else:
        kt = math.nan
    law, ms, e = pair_law_of(result)
    sc = result.scene
    mu = sc.stages[stage].friction if sc.stages[stage].friction is not None else sc.interactions.friction[0][0]
    d = g["d"][sel]
    fn_cap = analytic.hertz_force(d, law.Es, law.Rs) + analytic.normal_damping_coefficient(
        d, law.Es, law.Rs, ms, e) * g["vn"][sel]
    coulomb = float(np.mean(mu * np.abs(fn_cap[-n_tail:])))
    d_held = float(g["d"][sel][0])
    kt_an = float(analytic.mindlin_stiffness(d_held, law.Gs, law.Rs))
    return {
        "held_overlap": d_held,
        "friction": mu,
        "tangential_stiffness": kt,
        "analytic_tangential_stiffness": kt_an,
        "tangential_stiffness_rel_error": (kt - kt_an) / kt_an,
        "shear_plateau_force": plateau,
        "coulomb_limit": coulomb,
        "plateau_rel_error": (plateau - coulomb) / coulomb,
        "bridge_shear_modulus": kt * l_bridge / A_bridge,
        "shear_strength": plateau / A_bridge,
        "l_bridge": l_bridge,
        "A_bridge": A_bridge,
        "linear_samples": int(lin.sum()),
    }
