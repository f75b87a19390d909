"""What an experiment is: its parameters (:class:`Param`) and its recipe (:class:`Experiment`), which carries
everything the command line, the charts and the benchmark need to know about it."""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Any, Callable

from demwf.errors import InputError


@dataclass(frozen=True)
class Param:
    """One experiment parameter with its unit, default and allowed range.

    ``lo``/``hi`` bound the value (open bounds when ``lo_open``/``hi_open``);
    ``choices`` lists allowed strings; ``default=None`` means "derived" (the
    ``doc`` says from what).
    """

    name: str
    default: Any
    unit: str
    doc: str
    kind: type = float
    lo: float | None = None
    hi: float | None = None
    lo_open: bool = True
    hi_open: bool = True
    choices: tuple[str, ...] | None = None

    def range_text(self) -> str:
        if self.choices:
            return " | ".join(self.choices)
        if self.kind is bool:
            return "true | false"
        if self.kind is str:
            return "text"
        lo = "-inf" if self.lo is None else f"{self.lo:g}"
        hi = "inf" if self.hi is None else f"{self.hi:g}"
        lb = "(" if self.lo_open or self.lo is None else "["
        rb = ")" if self.hi_open or self.hi is None else "]"
        return f"{lb}{lo}, {hi}{rb}"

    def _fail(self, value) -> InputError:
        if isinstance(value, float):
            value = f"{value:g}"
        elif not isinstance(value, str) or not value or not value.isprintable() or value != value.strip():
            value = repr(value)  # an empty, blank or control-character value, shown as typed (and on one line)
        unit = f" {self.unit}" if self.unit and self.unit != "-" else ""
        return InputError(f"{self.name} = {value}: allowed range {self.range_text()}{unit}")

    def parse(self, text):
        """Value from command-line text (or a value already typed), checked against the range."""
        if text is None:
            return None
        if self.kind is bool:
            if isinstance(text, bool):
                value = text
            elif str(text).lower() in ("true", "1", "yes", "on"):
                value = True
            elif str(text).lower() in ("false", "0", "no", "off"):
                value = False
            else:
                raise self._fail(text)
        elif self.kind is str:
            value = str(text)
        else:
            try:
                value = self.kind(text)
            except (TypeError, ValueError):
                raise self._fail(text) from None
        self.check(value)
        return value

    def check(self, value):
        if value is None:
            return
        if self.choices and value not in self.choices:
            raise self._fail(value)
        if self.kind in (int, float):
            if not math.isfinite(value):
                raise self._fail(value)
            if self.lo is not None and (value < self.lo or (self.lo_open and value == self.lo)):
                raise self._fail(value)
            if self.hi is not None and (value > self.hi or (self.hi_open and value == self.hi)):
                raise self._fail(value)


@dataclass(frozen=True)
class Chart:
    """The default speed-accuracy chart: the knob swept, its values (as typed), the properties charted."""

    knob: str
    values: tuple[str, ...]
    properties: tuple[str, ...]


@dataclass(frozen=True)
class Bench:
    """An end-to-end benchmark of the experiment (``demwf bench NAME``): the settings fixed for it and the
    summary property printed beside the times.  ``variants`` (a parameter and its values), where given: the
    reference engine's cost per step of each value, the scenes stepped in turn in one process with the
    particles given a random spin of ``spin`` [rad/s] (``demwf bench NAME`` prints it after the end-to-end
    table)."""

    name: str
    fixed: dict = field(default_factory=dict)
    property: str = ""
    variants: tuple = ()
    spin: float = 0.0


@dataclass(frozen=True)
class Knob:
    """A setting that sets the numerical accuracy (``demwf run --error-budget``): the parameter, refined by
    dividing it by ``ratio``; its formal ``order`` (used when only one refinement is run); and, for a parameter
    whose default is derived (None), the summary key that holds the value the run used."""

    param: str
    ratio: float = 2.0
    order: float | None = None
    summary_key: str | None = None


@dataclass(frozen=True)
class Preset:
    """A named set of settings, chosen by ``--set preset=NAME``: the parameter values it stands for (values as
    typed; a parameter the user sets as well keeps the user's value), and ``substitutions``, the lines that say
    where the scene departs from what the preset names and why (printed before the run, kept in its summary as
    ``preset_substitutions``).  An engine's own substitutions (a restitution, a mesh for a cylinder) are the
    engine's to record, in the result's ``substitutions``."""

    values: dict[str, str] = field(default_factory=dict)
    substitutions: tuple[str, ...] = ()


@dataclass(frozen=True)
class Experiment:
    """A registered recipe.

    ``build_scene(p)`` returns a Scene (None for engine-free experiments);
    ``analyse(result, p)`` returns a flat dict of SI numbers;
    ``plot(result, summary, p, out_dir)`` writes PNG files and returns their paths;
    ``compute(p, out_dir)`` replaces all three for engine-free experiments;
    ``prepare(p, run) -> p`` makes what the scene needs first, e.g. a specimen:
    ``run(name, params, engine)`` runs (or reuses) another experiment and
    returns its Outcome; ``critical_step(p)`` [s], where given, is ``2 /
    omega_max`` of the stiffest interaction the run will have when it is not
    present at the start (an impact's contact at its peak overlap:
    demwf.physics.stability.time_step_limit); ``auto_speed(p, scene)``, where given,
    returns the quasi-static loading speed ``demwf run --auto`` takes
    (a demwf.workflows.auto.Choice, or None); ``size_economy``, where given, is the
    measured verdict on the smallest preset (what it keeps within the
    tolerance, what needs ``full``), printed by ``demwf run --auto``.

    What the faces show of it: ``shown`` the summary keys ``demwf run`` prints, in order, with their units;
    ``chart`` what ``demwf chart speed-accuracy`` sweeps by default (a :class:`Chart`); ``knobs`` the settings
    that set its numerical accuracy (:class:`Knob`, for ``demwf run --error-budget``); ``bench`` its role
    in ``demwf bench`` (a :class:`Bench`, for an end-to-end benchmark); ``order`` its place in ``demwf
    list``; ``caveat(p) -> str | None``, where given, says before a run starts why these parameters cannot
    give a stable run (printed on stderr, and kept in the summary as ``caveat``); ``presets`` the values of its
    ``preset`` parameter that stand for a set of other settings (:class:`Preset`, e.g. ``source``: the
    source's settings).
    """

    name: str
    title: str
    params: tuple[Param, ...]
    template: str | None = None
    build_scene: Callable | None = None
    analyse: Callable | None = None
    plot: Callable | None = None
    compute: Callable | None = None
    prepare: Callable | None = None
    doc: str = ""
    analysis_params: tuple[str, ...] = field(default_factory=tuple)
    critical_step: Callable | None = None
    auto_speed: Callable | None = None
    size_economy: str = ""
    shown: tuple[tuple[str, str], ...] = ()
    chart: Chart | None = None
    knobs: tuple[Knob, ...] = ()
    bench: Bench | None = None
    order: int = 1000
    caveat: Callable | None = None
    presets: dict[str, Preset] = field(default_factory=dict)

    def param(self, name: str) -> Param:
        for p in self.params:
            if p.name == name:
                return p
        raise InputError(
            f"unknown parameter {name!r} for experiment {self.name}; allowed: {', '.join(p.name for p in self.params)}"
        )

    def unit(self, key: str) -> str:
        """The unit of summary key ``key`` as this experiment shows it ('' when it does not)."""
        return dict(self.shown).get(key, "")

    def resolve(self, overrides: dict[str, Any] | None = None) -> dict[str, Any]:
        """Defaults, then the chosen preset's values (:class:`Preset`), then ``overrides`` (strings or values),
        each checked."""
        values = {p.name: p.default for p in self.params}
        given = {name: self.param(name).parse(text) for name, text in (overrides or {}).items()}
        preset = self.presets.get(given.get("preset", values.get("preset")))
        if preset is not None:
            values.update({k: self.param(k).parse(v) for k, v in preset.values.items()})
        values.update(given)
        return values

    def preset_substitutions(self, params: dict[str, Any]) -> tuple[str, ...]:
        """The substitutions of the preset ``params`` name (none without one)."""
        preset = self.presets.get(params.get("preset"))
        return preset.substitutions if preset is not None else ()
