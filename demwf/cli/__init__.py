"""The ``demwf`` command line.

    demwf list
    demwf params EXPERIMENT
    demwf generate EXPERIMENT|SCENE_FILE [--set NAME=VALUE ...] [-o DIR]
    demwf run EXPERIMENT|SCENE_FILE [--engine liggghts|reference] [--set NAME=VALUE ...] [--np N]
              [--threads N] [--json] [--force] [--vtk] [--auto] [--no-wait]
    demwf show RUN_DIR                    (several: mean and spread per engine, --keys k1,k2)
    demwf sweep EXPERIMENT|SCENE_FILE --grid NAME=V1,V2 [--grid ...] [--engine E ...] [--workers N]
                [--executor local|dask] [--scheduler ADDRESS] [--retry-failed]
    demwf chart speed-accuracy EXPERIMENT [--knob NAME=V1,V2,...] [--reference V] [--set NAME=V] [--engine E ...]
    demwf chart stability EXPERIMENT --stiffness NAME=V1,V2 [--dt F1,F2,...] [--set NAME=V] [--engine E ...]
    demwf export vtk RUN_DIR [-o DIR] [--every K]
    demwf analyse indentation FILE --radius R --width W [--depth-column C --force-column C]
    demwf analyse bending FILE --span L --width W --height H [--deflection-column C --force-column C]
    demwf bench [--sizes 1000,10000,50000] [--steps N] [--json]
    demwf bench setup [--sizes 10000,50000,200000]
    demwf bench indent|bend [--preset small|full] [--specimen RUN_DIR] [--parallel 2]
    demwf bench parts [--specimen RUN_DIR]
    demwf bench threads [--specimen RUN_DIR] [--parallel 2]
    demwf bench compile
    demwf clean [--runs DIR] [--older-than 7d] [--kind failed|interrupted|old] [--yes]

For an experiment, a value list ``--set mu=0.1,0.2`` runs one scene per value
(all combinations when several parameters have lists).  For a scene file
(``.toml``, ``.json`` or a directory with ``scene.json``), ``--set`` takes a
dotted path into the file and a JSON value: ``--set stages.0.steps=200``,
``--set particles.nx=40``.  Errors are one line on stderr with a non-zero
exit code: 2 bad input, 3 engine failure; an interrupted run (Ctrl-C or
SIGTERM) stops the engine's processes, is kept as ``*.interrupted-*`` and
exits with 130 (SIGINT) or 143 (SIGTERM).
"""

from __future__ import annotations

import argparse
import sys

from demwf.cli import benchmarks, calibrating, catalog, cleaning, inspection, running, studies
from demwf.errors import DemwfError
from demwf.version import __version__

#: the modules that add sub-commands, in the order ``demwf --help`` lists them
COMMANDS = (catalog, running, benchmarks, inspection, studies, calibrating, cleaning)


def build_parser() -> argparse.ArgumentParser:
    """The ``demwf`` parser: each module of :data:`COMMANDS` adds its own sub-commands."""
    ap = argparse.ArgumentParser(prog="demwf", description="Virtual material tests with DEM.")
    ap.add_argument("--version", action="version", version=f"demwf {__version__}")
    sub = ap.add_subparsers(dest="command", required=True)
    for module in COMMANDS:
        module.add(sub)
    return ap


def main(argv=None) -> int:
    from demwf.interrupts import Terminated, install

    args = build_parser().parse_args(argv)
    install()
    try:
        return args.func(args)
    except DemwfError as exc:
        print(f"demwf: error: {exc}", file=sys.stderr)
        return exc.exit_code
    except OSError as exc:  # a full disk or a read-only file system outside a run's own writing
        from demwf.workflows.runs import os_reason

        print(f"demwf: error: {os_reason(exc)}", file=sys.stderr)
        return 1
    except KeyboardInterrupt as exc:
        name = "SIGTERM" if isinstance(exc, Terminated) else "interrupt"
        print(f"demwf: {name}: the engine was stopped; the unfinished run was kept as *.interrupted-* and is not "
              "reused", file=sys.stderr)
        return 143 if isinstance(exc, Terminated) else 130
