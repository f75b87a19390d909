"""Registered experiments: small recipes of scene builder, template, analyses, plots.

Each module of this package that defines ``EXPERIMENT`` (an :class:`~demwf.experiments.base.Experiment`) is
registered under its name (as typed on the command line) when the registry is first read, so adding an
experiment means adding one module.  :func:`register` adds one defined elsewhere (a plug-in, a test).
"""

from __future__ import annotations

import importlib
import pkgutil

from demwf.errors import InputError
from demwf.experiments.base import Bench, Chart, Experiment, Knob, Param, Preset

__all__ = ["Bench", "Chart", "Experiment", "Knob", "Param", "Preset", "get", "names", "register", "all_experiments"]

_REGISTRY: dict[str, Experiment] = {}
_DISCOVERED = False


def _discover() -> None:
    global _DISCOVERED
    if _DISCOVERED:
        return
    found = []
    for info in pkgutil.iter_modules(__path__):
        module = importlib.import_module(f"{__name__}.{info.name}")
        if isinstance(getattr(module, "EXPERIMENT", None), Experiment):
            found.append(module.EXPERIMENT)
    for exp in sorted(found, key=lambda e: e.order):
        _REGISTRY.setdefault(exp.name, exp)
    _DISCOVERED = True


def register(experiment: Experiment) -> Experiment:
    """Register ``experiment`` under its name (replacing one registered under that name before)."""
    if not isinstance(experiment, Experiment):
        raise InputError(f"register({experiment!r}): an Experiment is needed")
    _discover()
    _REGISTRY[experiment.name] = experiment
    return experiment


def all_experiments() -> list[Experiment]:
    """Every registered experiment, in the order ``demwf list`` shows them."""
    _discover()
    return sorted(_REGISTRY.values(), key=lambda e: e.order)


def get(name: str) -> Experiment:
    """The experiment registered as ``name``."""
    _discover()
    if name not in _REGISTRY:
        raise InputError(f"unknown experiment {name!r}; allowed: {', '.join(names())}")
    return _REGISTRY[name]


def names() -> list[str]:
    """The registered experiments' names, in the order ``demwf list`` shows them."""
    return [e.name for e in all_experiments()]
