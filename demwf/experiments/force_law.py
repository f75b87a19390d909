"""E0 — the force–overlap law itself (no engine needed).

For r = 1e-6 m and G = 283 GPa: the net normal force F(d, gamma) of Hertz
contact plus linear cohesion for every contact-area variant (``sjkr`` exact
lens area, ``doubled`` lens area at twice the overlap, ``sjkr2`` linear term
4 pi R* d), as a surface and as curves for gamma = 5e9 and 1e10 J/m^3; the
equilibrium overlap, the pull-off force and its overlap, and the gamma range
in which an equilibrium exists at a physically sensible overlap, taken as
d_eq <= ``max_overlap_ratio`` r (small-strain Hertz).
"""

from __future__ import annotations

import csv

import numpy as np
from matplotlib.colors import SymLogNorm

from demwf import plotting
from demwf.experiments import Experiment, Param
from demwf.physics import analytic

PARAMS = (
    Param("radius", 1e-6, "m", "particle radius (both particles)", lo=0.0),
    Param("shear_modulus", 2.83e11, "Pa", "shear modulus G", lo=0.0),
    Param("poisson", 0.28, "-", "Poisson ratio", lo=-1.0, hi=0.5),
    Param("gamma_min", 1e8, "J/m^3", "smallest gamma of the surface", lo=0.0),
    Param("gamma_max", 2e10, "J/m^3", "largest gamma of the surface", lo=0.0),
    Param("n_gamma", 40, "-", "gamma values in the surface", kind=int, lo=2, lo_open=False),
    Param("max_overlap_ratio", 0.1, "-", "largest sensible d_eq / r", lo=0.0, hi=1.0, hi_open=False),
)
TABLE_GAMMAS = (1e9, 5e9, 1e10)
CURVE_GAMMAS = (5e9, 1e10)


def _law(p, gamma, variant):
    E = analytic.youngs_from_shear(p["shear_modulus"], p["poisson"])
    r = p["radius"]
    return analytic.PairLaw(r, r, E, p["poisson"], E, p["poisson"], gamma, variant)


def sensible_gamma_max(p, variant) -> float:
    """Largest gamma [J/m^3] whose equilibrium overlap is at most max_overlap_ratio r."""
    E = analytic.youngs_from_shear(p["shear_modulus"], p["poisson"])
    return analytic.gamma_for_overlap(p["radius"], E, p["poisson"], variant, p["max_overlap_ratio"])


def compute(p, out_dir):
    if p["gamma_max"] <= p["gamma_min"]:
        from demwf.errors import InputError

        raise InputError(f"gamma_max = {p['gamma_max']:g}: must exceed gamma_min = {p['gamma_min']:g} J/m^3")
    r = p["radius"]
    rows, summary = [], {}
    for variant in analytic.AREA_VARIANTS:
        for gamma in TABLE_GAMMAS:
            s = _law(p, gamma, variant).summary()
            s["equilibrium_overlap_ratio"] = s["equilibrium_overlap"] / r
            rows.append(s)
            for key in ("equilibrium_overlap", "pull_off_force", "pull_off_overlap", "tangent_stiffness",
                        "secant_stiffness"):
                summary[f"{variant}_gamma{gamma:g}_{key}"] = s[key]
        summary[f"{variant}_sensible_gamma_max"] = sensible_gamma_max(p, variant)
    with open(out_dir / "equilibrium.csv", "w", newline="") as fh:
        w = csv.DictWriter(fh, fieldnames=list(rows[0]))
        w.writeheader()
        w.writerows(rows)
    # the surface F(d, gamma) and its table
    gammas = np.geomspace(p["gamma_min"], p["gamma_max"], p["n_gamma"])
    dmax = 1.5 * _law(p, p["gamma_max"], "sjkr2").equilibrium_overlap()
    d = np.linspace(dmax / 400, dmax, 400)
    with open(out_dir / "force_law.csv", "w", newline="") as fh:
        w = csv.writer(fh)
        w.writerow(["variant", "gamma_J_m3", "overlap_m", "force_N"])
        for variant in analytic.AREA_VARIANTS:
            for gamma in gammas:
                for di, fi in zip(d, _law(p, gamma, variant).force(d)):
                    w.writerow([variant, f"{gamma:.6e}", f"{di:.6e}", f"{fi:.9e}"])
    files = [out_dir / "equilibrium.csv", out_dir / "force_law.csv"]
    for variant in analytic.AREA_VARIANTS:
        F = np.array([_law(p, g, variant).force(d) for g in gammas])
        fig, ax = plotting.figure(f"F(d, gamma), area variant {variant}", "overlap d [nm]", "gamma [J/m^3]")
        lim = np.abs(F).max()
        norm = SymLogNorm(linthresh=lim * 1e6 * 1e-4, vmin=-lim * 1e6, vmax=lim * 1e6)
        mesh = ax.pcolormesh(d * 1e9, gammas, F * 1e6, cmap="RdBu_r", norm=norm, shading="auto")
        deqs = [_law(p, g, variant).equilibrium_overlap() for g in gammas]
        ax.plot(np.array(deqs) * 1e9, gammas, "k-", lw=1, label="equilibrium F = 0")
        ax.set_yscale("log")
        ax.set_xlim(d[0] * 1e9, d[-1] * 1e9)
        fig.colorbar(mesh, ax=ax, label="net normal force [uN] (+ repulsive)")
        ax.legend(fontsize=8, loc="lower right")
        files.append(plotting.save(fig, out_dir / f"surface_{variant}.png"))
    fig, ax = plotting.figure("force-overlap law", "overlap d [nm]", "net normal force [uN] (+ repulsive)")
    d = np.linspace(dmax / 400, 2.0 * _law(p, max(CURVE_GAMMAS), "sjkr2").equilibrium_overlap(), 400)
    for i, gamma in enumerate(CURVE_GAMMAS):
        for variant, ls in zip(analytic.AREA_VARIANTS, ("-", "--", ":")):
            law = _law(p, gamma, variant)
            ax.plot(d * 1e9, law.force(d) * 1e6, ls, color=f"C{i}", label=f"gamma {gamma:g}, {variant}")
    ax.axhline(0, color="k", lw=0.5)
    ax.legend(fontsize=7)
    files.append(plotting.save(fig, out_dir / "curves.png"))
    return summary, files


EXPERIMENT = Experiment(
    name="force-law",
    title="E0: the force-overlap law of Hertz + linear cohesion (no engine)",
    order=10,
    # no shown keys: its summary is one set per cohesion variant and gamma (every number is printed)
    params=PARAMS,
    compute=compute,
    doc=__doc__,
)
