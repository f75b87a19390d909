"""``demwf analyse KIND FILE``: the experiments' curve analyses on a table demwf did not produce.

Each function reads the table (:func:`demwf.analysis.curves.read_xy_table`:
a CSV with a header, or a number table such as a LIGGGHTS ``fix print``
file), converts it to SI with the given scale factors, runs the same pure
analysis as the experiment, and writes ``summary.json`` and a plot into
``out``.  Bad options and tables raise :class:`InputError` naming the option
or the row.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from demwf import plotting
from demwf.analysis import bending as bd
from demwf.analysis import indentation as ind
from demwf.analysis.curves import phases, read_xy_table
from demwf.analysis.figures import force_deflection
from demwf.errors import InputError
from demwf.workflows import runs

MIN_SAMPLES = 11


def _positive(args, names, what):
    for name in names:
        v = getattr(args, name)
        if v is None or not v > 0:
            raise InputError(f"--{name} = {v}: allowed range (0, inf) m (the {what}'s {name})")


def _read(path: Path, x_column, y_column, x_name, x_scale, y_scale):
    if not path.exists():
        raise InputError(f"FILE = {str(path)!r}: no such file")
    if not path.is_file():
        raise InputError(f"FILE = {str(path)!r}: not a file (a directory?); give a CSV or number table")
    try:
        x, y = read_xy_table(path, x_column, y_column, x_name, "force")
    except UnicodeDecodeError:
        raise InputError(f"FILE = {str(path)!r}: not a text table (a binary file?)") from None
    if len(x) < MIN_SAMPLES:
        raise InputError(f"FILE = {str(path)!r}: {len(x)} samples; at least {MIN_SAMPLES} are needed")
    return x * x_scale, y * y_scale


def _plausible(path: Path, x, F, x_name: str, limit: float, limit_name: str) -> None:
    """Refuse, in one line, a record whose force or length would be misread: the push counted negative (a
    sign convention), or lengths beyond what the tool allows (a unit off by 1e3 or 1e6)."""
    loading, _ = phases(x)
    Fl = F[loading]
    if Fl.max() <= 0 or (np.median(Fl) < 0 and -Fl.min() > Fl.max()):
        raise InputError(f"FILE = {str(path)!r}: the force is negative while loading (peak {Fl.min():.4g} N): a "
                         f"push must be positive; give --force-scale with a minus sign (e.g. -1, or -1e-3 for mN)")
    if x.max() > limit:
        raise InputError(f"FILE = {str(path)!r}: the largest {x_name}, {x.max():.4g} m, exceeds the {limit_name} "
                         f"({limit:.4g} m): is the {x_name} unit right? (--{x_name}-scale, e.g. 1e-3 for mm, "
                         "1e-6 for um)")


def indentation(args, path: Path, out: Path) -> dict:
    """Indentation analyses of a force–depth table (``args``: radius, width [m], columns, scales, resolution)."""
    _positive(args, ("radius", "width"), "indenter")
    h, F = _read(path, args.depth_column, args.force_column, "depth", args.depth_scale, args.force_scale)
    _plausible(path, h, F, "depth", args.radius, "indenter radius")
    loading, unloading = phases(h)
    try:
        s = ind.curve(h, F, args.radius, loading, unloading, min_recovery=args.resolution)
    except ValueError as exc:
        raise InputError(f"FILE = {str(path)!r}: {exc}") from None
    s = {"file": str(path), "indenter_radius": args.radius, "width": args.width, **s}
    out.mkdir(parents=True, exist_ok=True)
    fig, ax = plotting.figure(f"indentation: {path.name}", "depth [um]", "force [mN]")
    ax.plot(h * 1e6, F * 1e3, "-", lw=1, label="record")
    S, hy, Fy = s["indentation_stiffness"], s["elastic_limit_depth"], s["elastic_limit_force"]
    x = np.linspace(0, hy, 20)
    ax.plot(x * 1e6, (Fy - S * (hy - x)) * 1e3, "k--", lw=1, label=f"elastic fit, S = {S:.3g} N/m")
    ax.axvspan(s["elastic_limit_depth_low"] * 1e6, s["elastic_limit_depth_high"] * 1e6, color="C3", alpha=0.15,
               label="elastic limit (95 %)")
    ax.legend(fontsize=8)
    plotting.save(fig, out / "load_depth.png")
    return s


def bending(args, path: Path, out: Path) -> dict:
    """Bending analyses of a force–deflection table (``args``: span, width, height [m], poisson, columns,
    scales)."""
    _positive(args, ("span", "width", "height"), "beam")
    if not -1.0 < args.poisson < 0.5:
        raise InputError(f"--poisson = {args.poisson}: allowed range (-1, 0.5) - (the beam's, for the shear "
                         "correction)")
    d, F = _read(path, args.deflection_column, args.force_column, "deflection", args.deflection_scale,
                 args.force_scale)
    _plausible(path, d, F, "deflection", args.span / 2, "half span")
    loading, unloading = phases(d)
    try:
        s = bd.curve(d, F, args.span, args.width, args.height, loading, unloading, poisson=args.poisson)
    except ValueError as exc:
        raise InputError(f"FILE = {str(path)!r}: {exc}") from None
    s = {"file": str(path), "span": args.span, "beam_width": args.width, "beam_height": args.height, **s}
    out.mkdir(parents=True, exist_ok=True)
    fig, ax = plotting.figure(f"three-point bending: {path.name}", "deflection from the corrected zero [um]",
                              "force [mN]")
    force_deflection(ax, d - s["toe_deflection"], F, s)  # the fit, the limit and the drops are from that zero
    plotting.save(fig, out / "force_deflection.png")
    return s


KINDS = {"indentation": indentation, "bending": bending}

#: per kind: the summary keys ``demwf analyse`` prints, with their units
SHOWN = {
    "indentation": (("indentation_stiffness", "N/m"), ("initial_stiffness", "N/m"), ("elastic_limit_depth", "m"),
                    ("elastic_limit_force", "N"), ("indentation_modulus", "Pa"), ("tabor_yield", "Pa"), ("unloading_stiffness", "N/m"),
                    ("contact_depth", "m"), ("indentation_modulus_unloading", "Pa"), ("hardness", "Pa"),
                    ("line_contact_modulus", "Pa"), ("line_hardness", "Pa"), ("max_depth", "m"),
                    ("unloading_reason", "")),
    "bending": (("max_force", "N"), ("elastic_limit_force", "N"), ("flexural_stiffness", "N/m"),
                ("flexural_modulus", "Pa"), ("flexural_modulus_timoshenko", "Pa"), ("elastic_limit_deflection", "m"),
                ("elastic_limit_stress", "Pa"), ("n_load_drops", ""), ("first_drop_deflection", "m"),
                ("first_drop_force", "N"), ("flexural_yield", "Pa"), ("first_drop_reason", ""),
                ("flexural_strength", "Pa"), ("flexural_stress_conventional", "Pa"), ("failure_side", ""),
                ("residual_deflection", "m"), ("beam_width", "m"), ("beam_height", "m"), ("span", "m")),
}


def analyse(kind: str, args) -> dict:
    """Run ``kind`` on ``args.file``; write summary.json and the plot into ``args.output`` (default
    ``FILE-KIND``); return the summary."""
    if kind not in KINDS:
        raise InputError(f"analyse {kind!r}: allowed values {', '.join(KINDS)}")
    path = Path(args.file)
    out = Path(args.output) if args.output else path.with_name(f"{path.stem}-{kind}")
    s = KINDS[kind](args, path, out)
    runs.write_json(out / "summary.json", s)
    s["run_dir"] = str(out)
    s["experiment"] = f"analyse {kind}"
    return s
