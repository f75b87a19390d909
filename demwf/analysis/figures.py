"""Figures shared by an experiment and ``demwf analyse``: the same record drawn the same way."""

from __future__ import annotations

import numpy as np


def force_deflection(ax, d, F, s) -> None:
    """Draw a force–deflection record [m, N], deflections from the corrected zero (``d`` less the summary's
    ``toe_deflection``), with the elastic fit, the elastic limit, the load drops and ISO 178's conventional
    deflection when the record reaches it."""
    ax.plot(d * 1e6, F * 1e3, "-", lw=1, label="record")
    S, dy, Fy = s["flexural_stiffness"], s["elastic_limit_deflection"], s["elastic_limit_force"]
    x = np.linspace(max(0.0, dy - Fy / S) if S > 0 else 0.0, dy, 20)
    ax.plot(x * 1e6, (Fy - S * (dy - x)) * 1e3, "k--", lw=1,
            label=f"elastic fit: E = {s['flexural_modulus'] / 1e9:.3g} GPa (Timoshenko "
                  f"{s['flexural_modulus_timoshenko'] / 1e9:.3g})")
    ax.axvspan(s["elastic_limit_deflection_low"] * 1e6, s["elastic_limit_deflection_high"] * 1e6, color="C3",
               alpha=0.15, label="elastic limit (95 %)")
    for k, dr in enumerate(s["load_drops"]):
        ax.plot([dr["deflection"] * 1e6, dr["deflection_after"] * 1e6],
                [dr["force_before"] * 1e3, dr["force_after"] * 1e3], "v-", color="C3", ms=5,
                label="load drops" if k == 0 else None)
    if np.isfinite(s.get("flexural_stress_conventional", np.nan)):
        ax.axvline((s["conventional_deflection"] - s["toe_deflection"]) * 1e6, color="C2", lw=0.8, ls="-.",
                   label=f"ISO 178 conventional deflection: {s['flexural_stress_conventional'] / 1e6:.3g} MPa")
    ax.legend(fontsize=7)
