"""Analyses of bonded-pair tests: stiffnesses from the sampled bond loads, the break, the analytic values.

The loads are those of the bond on the pair's second particle j (result
``/bond_probes``: force [N], moment [N m] without the lever torque); the
imposed displacement is j's probe displacement [m], the imposed angle its
prescribed spin times the time [rad].  The analytic values follow from the
bond model (demwf.scene.bonds): axial ``S_n A_b``, shear ``S_t A_b``, twisting
``S_t J_b``, bending ``S_n J_b`` (source) or ``S_n I_b`` (Potyondy &
Cundall) for the stiffnesses, and for the break the loads at which the
tensile stress ``F_n / A_b + |M_t| r_b / B`` reaches ``sigma_max`` or the
shear stress ``|F_t| / A_b + c |M_n| r_b / J_b`` reaches ``tau_max``.
"""

from __future__ import annotations

import math

import numpy as np

from demwf.scene.bonds import BREAK_MODES

#: component and sign of each stiffness: (quantity, axis)
_STIFFNESS = {"axial_stiffness": ("force", 2), "shear_stiffness": ("force", 0), "bending_stiffness": ("moment", 0),
              "torsional_stiffness": ("moment", 2)}
_MODE_STIFFNESS = {"tension": ("axial_stiffness",), "shear": ("shear_stiffness",), "bending": ("bending_stiffness",),
                   "twisting": ("torsional_stiffness",), "combined": ("axial_stiffness", "bending_stiffness")}


def analytic_break(model, mode: str) -> dict:
    """The analytic break of one bond under ``mode``: the displacement [m] or angle [rad] of each imposed
    motion at the break (``motion``: axial, shear, bend, twist), the force [N] and moment [N m] there and the
    expected ``mode`` (tensile or shear).  ``combined`` imposes the axial and bending motions that alone
    would each break the bond at once: together they break it at half of them (``fraction``)."""
    k = model.stiffnesses()
    if model.law == "harmonic":
        # a central spring never breaks: impose the motion that would break the parallel bond of the same k
        d = 1e-9
        return {"motion": {"axial": d}, "force": math.nan, "moment": math.nan, "mode": "intact", "fraction": 1.0}
    s = model.section()
    rb, sig, tau = model.radius, model.tensile_strength or math.inf, model.shear_strength or math.inf
    if mode == "tension":
        F = sig * s["A"]
        return {"motion": {"axial": F / k["axial"]}, "force": F, "moment": 0.0, "mode": "tensile", "fraction": 1.0}
    if mode == "shear":
        F = tau * s["A"]
        return {"motion": {"shear": F / k["shear"]}, "force": F, "moment": 0.0, "mode": "shear", "fraction": 1.0}
    if mode == "bending":
        M = sig * s["B"] / rb
        return {"motion": {"bend": M / k["bending"]}, "force": 0.0, "moment": M, "mode": "tensile", "fraction": 1.0}
    if mode == "twisting":
        M = tau * s["J"] / (s["c_twist"] * rb)
        return {"motion": {"twist": M / k["twisting"]}, "force": 0.0, "moment": M, "mode": "shear", "fraction": 1.0}
    if mode == "combined":
        F, M = sig * s["A"], sig * s["B"] / rb
        return {"motion": {"axial": F / k["axial"], "bend": M / k["bending"]}, "force": 0.5 * F, "moment": 0.5 * M,
                "mode": "tensile", "fraction": 0.5}
    raise ValueError(f"mode = {mode!r}: allowed tension, shear, bending, twisting, combined")


def pair_series(result, row: int = 0) -> dict:
    """Samples of bond ``row``: step, force and moment on j (n, 3) and their magnitudes, j's displacement [m]
    and imposed rotation angle [rad] (its prescribed spin times the time since the start)."""
    b = result.bond_probe(row)
    sc = result.scene
    t = result.time - result.time[0]
    spin = np.zeros(3)
    for g, mo in sc.motions.items():
        if g == "upper" and mo.angular_velocity is not None:
            spin = np.array(mo.angular_velocity)
    return {"step": result.step, "force_vec": b["force"], "moment_vec": b["moment"],
            "force": np.linalg.norm(b["force"], axis=1), "moment": np.linalg.norm(b["moment"], axis=1),
            "stress": b["stress"], "displacement": result.probe("upper")["displacement"],
            "angle": t[:, None] * spin[None, :]}


def _slope(x, y) -> float:
    if len(x) < 3 or np.ptp(x) == 0:
        return math.nan
    return float(np.polyfit(x, y, 1)[0])


def pair_summary(result, mode: str) -> dict:
    """Stiffnesses, break and analytic values of a ``pair-bonded`` run (see the module docstring)."""
    sc = result.scene
    bm = sc.bond_model
    s = pair_series(result)
    br = result.broken
    broke = len(br["bond"]) > 0
    brk_step = int(br["step"][0]) if broke else -1
    before = s["step"] < brk_step if broke else np.ones(len(s["step"]), bool)
    out = {k: math.nan for k in _STIFFNESS}
    for key in _MODE_STIFFNESS[mode]:
        q, ax = _STIFFNESS[key]
        x = s["displacement"][before, ax] if q == "force" else s["angle"][before, ax]
        out[key] = -_slope(x, s[f"{q}_vec"][before, ax])
    ana = analytic_break(bm, mode)
    k = bm.stiffnesses()
    exp = {"axial_stiffness": k["axial"], "shear_stiffness": k["shear"], "bending_stiffness": k["bending"],
           "torsional_stiffness": k["twisting"]}
    for key in _MODE_STIFFNESS[mode]:
        out[f"analytic_{key}"] = exp[key]
        out[f"{key}_error"] = out[key] / exp[key] - 1.0 if exp[key] else math.nan
    out["break_mode"] = BREAK_MODES[int(br["mode"][0])] if broke else "intact"
    out["break_step"] = brk_step
    out["break_time"] = float(br["time"][0]) if broke else math.nan
    out["max_force"] = float(s["force"][before].max()) if before.any() else math.nan
    out["max_moment"] = float(s["moment"][before].max()) if before.any() else math.nan
    out["break_force"] = out["max_force"] if broke else math.nan
    out["break_moment"] = out["max_moment"] if broke else math.nan
    out["analytic_break_force"] = ana["force"]
    out["analytic_break_moment"] = ana["moment"]
    out["analytic_break_mode"] = ana["mode"]
    for q in ("force", "moment"):
        a = ana[q]
        out[f"break_{q}_error"] = out[f"break_{q}"] / a - 1.0 if a and math.isfinite(a) else math.nan
    out["n_bonds"] = len(sc.bonds)
    out["bonds_broken"] = int(broke)
    return out
