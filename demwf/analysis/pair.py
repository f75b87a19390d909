"""Analyses of two-particle results (E5 tensile, E6 shear): pure functions of a Result.

Conventions: the probes ``lower`` and ``upper`` are particles 1 and 2; the
normal ``n`` points from lower to upper; the overlap is
``d = r1 + r2 - |x2 - x1|``.  The force on the upper particle along ``n`` is
positive when repulsive, so the tensile (attractive) force is ``-F.n``.

With clamps (probes ``clamp_upper_k`` and ``clamp_lower_k``), the force
of the pair is read where the source read it: on the upper clamps, which
push the upper particle against the lower one (their sum is the force the
lower particle exerts on the upper one, less the upper particle's inertia
``m a``); the clamps' travel is the displacement such a test records.
"""

from __future__ import annotations

import math

import numpy as np

from demwf.physics import analytic


def geometry(result) -> dict[str, np.ndarray]:
    """Overlap d [m], unit normal n, normal force on the upper particle F_n [N],
    tangential force vector F_t [N] and approach speed v_n [m/s] per sample."""
    lo, up = result.probe("lower"), result.probe("upper")
    r1, r2 = result.particles["radius"][:2]
    dx = up["position"] - lo["position"]
    dist = np.linalg.norm(dx, axis=1)
    n = dx / dist[:, None]
    clamps = clamp_probes(result, "upper")
    F = sum(result.probe(c)["force"] for c in clamps) if clamps else up["force"]
    Fn = np.einsum("ij,ij->i", F, n)
    Ft = F - Fn[:, None] * n
    vrel = up["velocity"] - lo["velocity"]
    vn_approach = -np.einsum("ij,ij->i", vrel, n)
    return {"d": r1 + r2 - dist, "n": n, "Fn": Fn, "Ft": Ft, "vn": vn_approach, "dist": dist}


def pair_law_of(result) -> tuple[analytic.PairLaw, float, float]:
    sc = result.scene
    m = sc.materials[0]
    r1, r2 = result.particles["radius"][:2]
    it = sc.interactions
    gamma = it.cohesion_energy_density[0][0]
    law = analytic.PairLaw(r1, r2, m.E, m.poisson, m.E, m.poisson, gamma, sc.contact.cohesion,
                           it.cohesion_radius_ratio[0][0] if it.cohesion_radius_ratio else 1.0,
                           it.tangential_scale[0][0] if it.tangential_scale else 1.0)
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
    if clamp_probes(result, "upper"):
        out.update(_clamp_stiffness(result, att, win, Fa, an["tangent_stiffness"]))
    return out


def clamp_probes(result, which: str) -> list[str]:
    """Names of the probes on the ``lower`` or ``upper`` particle's clamps (none without clamps)."""
    return [pr.name for pr in result.scene.output.probes if pr.name.startswith(f"clamp_{which}_")]


def clamp_travel(result, axis: int) -> np.ndarray:
    """Mean displacement [m] of the upper clamps along ``axis`` less the lower clamps', from the first sample."""

    def mean_pos(which):
        return np.mean([result.probe(c)["position"][:, axis] for c in clamp_probes(result, which)], axis=0)

    u = mean_pos("upper") - mean_pos("lower")
    return u - u[0]


def _in_series(k_bridge: float, meta: dict) -> dict:
    """Analytic stiffness [N/m] of the bridge in series with the two clamp cages, the clamps sliding and sticking
    (``cage_stiffness_*``, demwf.experiments.pair_common.clamp_geometry)."""
    return {f"analytic_clamp_stiffness_{m}": 1.0 / (1.0 / k_bridge + 2.0 / meta[f"cage_stiffness_{m}"])
            for m in ("slip", "stick")}


def _clamp_stiffness(result, att, win, Fa, k_bridge: float) -> dict:
    """The stiffness a clamped test records: -dF_n/du at F_n = 0 against the clamps' travel u (quadratic fit over
    the same samples as the tangent stiffness), and its analytic values (:func:`_in_series`)."""
    u = clamp_travel(result, 2)[att]
    kc = float("nan")
    if win.sum() >= 3:
        c = np.polyfit(u[win] - u[win].mean(), Fa[win], 2)
        roots = np.roots(c)
        real = roots[np.isreal(roots)].real
        if len(real):
            x0 = real[np.argmin(np.abs(real))]
            kc = float(-(2 * c[0] * x0 + c[1]))
    return {"clamp_tangent_stiffness": kc} | _in_series(k_bridge, result.scene.meta)


def shear_displacement(result, sel) -> np.ndarray:
    """x of the upper particle less the lower one's [m] over the samples ``sel``, from the first of them."""
    x = result.probe("upper")["position"][sel, 0] - result.probe("lower")["position"][sel, 0]
    return x - x[0]


def shear(result, l_bridge: float, A_bridge: float, stage: int = 1) -> dict:
    """Tangential stiffness, plateau force and bridge shear properties of E6.

    The shear force is the tangential part of the force on the upper particle
    along -x (it resists the +x motion); the displacement is the upper
    particle's x less the lower one's, from the start of ``stage``.  With
    clamps also ``clamp_tangential_stiffness`` against the clamps' travel and
    its analytic values (the Mindlin stiffness in series with the cages),
    ``shear_plateau_clamp_travel`` [m] and ``spin_max`` [rad/s], the largest
    spin of either particle over the stage.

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
    x = shear_displacement(result, sel)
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
    kt_an = float(law.tangential_stiffness(d_held))
    extra = {}
    if clamp_probes(result, "upper"):
        u = clamp_travel(result, 0)[sel]
        u = u - u[0]
        extra["clamp_tangential_stiffness"] = float(np.polyfit(u[lin], Fs[lin], 1)[0]) if lin.sum() >= 2 else math.nan
        extra |= _in_series(kt_an, sc.meta)
        extra["shear_plateau_clamp_travel"] = float(u[-1])
        extra["spin_max"] = max(float(np.abs(result.probe(q)["omega"][sel]).max()) for q in ("lower", "upper"))
    return extra | {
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
