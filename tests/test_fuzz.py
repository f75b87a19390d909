"""Fuzzed input (hypothesis): every experiment's parameters and the scene files.

The invariant: a one-line :class:`InputError` (exit 2) and nothing written,
or a valid deck.  Never another exception.  Values are drawn inside and
outside each parameter's range, at and beside its bounds, NaN, inf, huge,
tiny, of the wrong type, and under unknown names; scene files are random
TOML/JSON mutations of the example scene, with random particle tables.
A sample of in-range decks is given to LIGGGHTS for a 0-step run.

Examples per CI run: :data:`PER_EXPERIMENT` x 12 experiments +
:data:`SCENE_FILES` scene files (the figure is in docs/reliability.md).
"""

from __future__ import annotations

import copy
import functools
import itertools
import json
import math
import re
import subprocess
import tomllib
from pathlib import Path

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from demwf import engines, experiments
from demwf.engines import RunOptions
from demwf.errors import InputError
from demwf.specimens.sources import load_scene
from demwf.workflows import runs

ROOT = Path(__file__).resolve().parents[1]
EXAMPLE = ROOT / "examples" / "cylinder_press.toml"
PER_EXPERIMENT = 150
SCENE_FILES = 400
OPTS = RunOptions(substitute_restitution=0.5, progress=False)
#: settings under the fuzzed ones where LIGGGHTS cannot run the default (it has harmonic bonds only)
BASE = {"pair-bonded": {"law": "harmonic"}, "beam-bonded": {"law": "harmonic", "test": "wave"},
        "lattice-bonded": {"bond": "harmonic"}}


def needs_run(exp) -> bool:
    """The scene is made from another run: a prerequisite (prepare), or a specimen its defaults lack."""
    return _needs_run(exp.name)


@functools.cache
def _needs_run(name: str) -> bool:
    exp = experiments.get(name)
    if exp.prepare is not None:
        return True
    try:
        runs.build(exp, exp.resolve(BASE.get(exp.name, {})))
    except InputError as exc:
        return "specimen" in str(exc)
    return False
FUZZ = settings(max_examples=PER_EXPERIMENT, deadline=None, derandomize=True, database=None,
                suppress_health_check=[HealthCheck.too_slow, HealthCheck.function_scoped_fixture,
                                       HealthCheck.data_too_large])
_counter = itertools.count()

JUNK = st.one_of(
    st.sampled_from(["nan", "NaN", "inf", "-inf", "1e308", "-1e308", "1e-308", "1e999", "", " ", "0", "-0", "-1",
                     "true", "none", "null", "1,2", "[1]", "0x10", "1e", "--", "\x00", "é"]),
    st.text(max_size=12),
    st.floats(allow_nan=True, allow_infinity=True).map(repr),
    st.integers(min_value=-(10**30), max_value=10**30).map(str),
)


def in_range(p) -> st.SearchStrategy:
    """Text of a value inside ``p``'s range: near the default (factor 1/10 to 10), or at/next to a bound."""
    if p.choices:
        return st.sampled_from(p.choices)
    if p.kind is bool:
        return st.sampled_from(["true", "false"])
    if p.kind is str:
        return st.just(str(p.default)) if p.default is not None else st.text(max_size=8)
    lo = -math.inf if p.lo is None else p.lo
    hi = math.inf if p.hi is None else p.hi
    centre = p.default if isinstance(p.default, (int, float)) and p.default else (1.0 if lo < 1 < hi else lo + 1)

    def clip(x):
        x = min(max(x, lo), hi)
        if p.kind is int:
            x = int(round(x))
        return x

    near = st.floats(min_value=-1.0, max_value=1.0).map(lambda e: clip(centre * 10**e))
    bounds = [b for b in (p.lo, p.hi) if b is not None and math.isfinite(b)]
    edge = st.sampled_from(bounds).flatmap(
        lambda b: st.sampled_from([b, b * (1 + 1e-9) + 1e-300, b * (1 - 1e-9) - 1e-300])) if bounds else near
    return st.one_of(near, near, edge).map(lambda v: repr(v) if isinstance(v, float) else str(v))


@st.composite
def overrides(draw, exp):
    names = draw(st.lists(st.sampled_from([p.name for p in exp.params]), max_size=4, unique=True))
    out = {}
    for name in names:
        p = exp.param(name)
        out[name] = draw(st.one_of(in_range(p), in_range(p), JUNK))
    if draw(st.integers(0, 9)) == 0:
        out[draw(st.sampled_from(["bogus", "Gamma", "dt ", "seed.1", ""]))] = draw(JUNK)
    return out


def one_line(exc: InputError) -> None:
    text = str(exc)
    assert text and "\n" not in text and exc.exit_code == 2, text


def generate(exp, given: dict, out: Path):
    """resolve -> scene -> deck in ``out``: the CLI's ``generate`` without the printing."""
    params = exp.resolve(given)
    if exp.compute is not None or (needs_run(exp) and not params.get("specimen")):
        return None  # no deck of its own (engine-free, or a specimen is run first: tests/test_bad_files.py)
    scene = runs.build(exp, params)
    try:
        return runs.generate(scene, out, runs._with_template(exp, OPTS))
    except InputError as exc:
        try:  # a valid scene that LIGGGHTS cannot run (a spin, a parallel bond) is for the reference engine
            engines.check(engines.get("reference"), scene, OPTS)
        except InputError:
            raise exc from None
        one_line(exc)
        assert not out.exists()
        return None


@pytest.mark.parametrize("name", experiments.names())
def test_fuzzed_parameters_give_one_line_or_a_deck(name, tmp_path):
    exp = experiments.get(name)
    seen = {"error": 0, "deck": 0, "resolved": 0}

    @FUZZ
    @given(overrides(exp))
    def check(given):
        out = tmp_path / f"d{next(_counter)}"
        try:
            deck = generate(exp, {**BASE.get(name, {}), **given}, out)
        except InputError as exc:
            one_line(exc)
            assert not out.exists(), f"{given}: an error, yet {out} was written"
            seen["error"] += 1
            return
        if deck is None:
            seen["resolved"] += 1
            return
        assert (deck / "deck.in").stat().st_size > 0 and (deck / "scene.json").exists()
        seen["deck"] += 1

    check()
    assert seen["error"] > 10 and seen["deck"] + seen["resolved"] > 10, seen  # both sides were exercised
    assert sum(seen.values()) >= PER_EXPERIMENT, seen


def _mutate(draw, data):
    """A random change of a nested dict/list: a value replaced, a key dropped or added, a type changed."""
    paths = []

    def walk(node, path):
        items = node.items() if isinstance(node, dict) else enumerate(node) if isinstance(node, list) else ()
        for k, v in items:
            paths.append(path + (k,))
            walk(v, path + (k,))

    walk(data, ())
    path = draw(st.sampled_from(paths))
    parent = data
    for k in path[:-1]:
        parent = parent[k]
    key = path[-1]
    old = parent[key]
    action = draw(st.sampled_from(["value", "value", "drop", "type", "scale", "add"]))
    if action == "drop" and isinstance(parent, dict):
        del parent[key]
    elif action == "type":
        parent[key] = draw(st.sampled_from(["x", [], {}, True, None, [1, 2, 3], {"a": 1}]))
    elif action == "scale" and isinstance(old, (int, float)) and not isinstance(old, bool):
        parent[key] = old * draw(st.sampled_from([-1, 0, 1e-30, 1e30, math.nan, math.inf, 0.5, 2]))
    elif action == "add" and isinstance(parent, dict):
        parent[draw(st.text(min_size=1, max_size=6))] = draw(st.integers() | st.text(max_size=4))
    else:
        parent[key] = draw(st.one_of(st.floats(allow_nan=True, allow_infinity=True), st.integers(),
                                     st.text(max_size=6), st.booleans()))


def _particles(draw, n):
    """A random particle table (CSV text) inside the example's box, ids from its probe's (136) on; now and then
    a broken row."""
    rows = ["id,x,y,z,radius,type"]
    for i in range(n):
        row = [136 + i, draw(st.floats(1e-4, 1.9e-3)), draw(st.floats(1e-4, 1.1e-3)), draw(st.floats(1e-4, 2.5e-3)),
               draw(st.floats(2e-5, 1e-4)), 1]
        if draw(st.integers(0, 8)) == 0:
            row[draw(st.integers(0, 5))] = draw(st.sampled_from(["nan", "", "x", "-1", "0", "1e400", "3e-3"]))
        rows.append(",".join(map(str, row)))
    return "\n".join(rows) + "\n"


@st.composite
def scene_files(draw):
    data = tomllib.loads(EXAMPLE.read_text())
    for _ in range(draw(st.sampled_from([0, 1, 1, 2, 3]))):
        _mutate(draw, data)
    table = _particles(draw, draw(st.integers(0, 6))) if draw(st.integers(0, 3)) == 0 else None
    return data, table, draw(st.sampled_from(["json", "toml", "toml", "json", "broken"]))


def _toml(data) -> str:
    """A TOML writer good enough for the mutated example (tomllib reads; the standard library writes none)."""
    lines = []

    def value(v):
        if isinstance(v, bool):
            return "true" if v else "false"
        if isinstance(v, float):
            return "nan" if math.isnan(v) else ("inf" if v > 0 else "-inf") if math.isinf(v) else repr(v)
        if isinstance(v, (int,)):
            return str(v)
        if isinstance(v, str):
            return json.dumps(v)
        if isinstance(v, list):
            return "[" + ", ".join(value(x) for x in v) + "]"
        if isinstance(v, dict):
            return "{" + ", ".join(f"{json.dumps(k)} = {value(x)}" for k, x in v.items()) + "}"
        return json.dumps(str(v))

    for k, v in data.items():
        lines.append(f"{json.dumps(k)} = {value(v)}")
    return "\n".join(lines) + "\n"


def test_fuzzed_scene_files_give_one_line_or_a_deck(tmp_path):
    seen = {"error": 0, "deck": 0}

    @settings(FUZZ, max_examples=SCENE_FILES)
    @given(scene_files())
    def check(case):
        data, table, fmt = case
        d = tmp_path / f"s{next(_counter)}"
        d.mkdir()
        data = copy.deepcopy(data)
        if table is not None:
            (d / "particles.csv").write_text(table)
            data["particles"] = {"file": "particles.csv"}
        if fmt == "json":
            path = d / "scene.json"
            path.write_text(json.dumps(data, default=str, allow_nan=True))
        else:
            path = d / "scene.toml"
            text = _toml(data)
            path.write_text(text[: len(text) // 2] if fmt == "broken" else text)
        before = sorted(p.name for p in d.iterdir())
        out = d / "deck"
        try:
            scene = load_scene(path)
            runs.generate(scene, out, OPTS)
        except InputError as exc:
            one_line(exc)
            assert sorted(p.name for p in d.iterdir()) == before, "an error, yet something was written"
            seen["error"] += 1
            return
        assert (out / "deck.in").stat().st_size > 0
        seen["deck"] += 1

    check()
    assert seen["error"] > 20 and seen["deck"] > 20, seen
    assert sum(seen.values()) >= SCENE_FILES, seen


def _zero_steps(deck: Path) -> None:
    text = deck.read_text()
    deck.write_text(re.sub(r"^run(\s+)\d+", r"run\g<1>0", text, flags=re.M))


def _has_deck(name: str) -> bool:
    """LIGGGHTS can run the experiment at its defaults (over :data:`BASE`): not pair-bonded, which spins a sphere."""
    import tempfile

    exp = experiments.get(name)
    if exp.compute is not None or needs_run(exp):
        return False
    with tempfile.TemporaryDirectory() as d:
        return generate(exp, dict(BASE.get(name, {})), Path(d) / "deck") is not None


@pytest.mark.parametrize("name", [n for n in experiments.names() if _has_deck(n)])
def test_in_range_decks_are_accepted_by_liggghts(name, tmp_path):
    """The default and three random in-range settings per experiment, each run by LIGGGHTS for 0 steps."""
    exp = experiments.get(name)
    rng = np.random.default_rng(7)
    cases = [dict(BASE.get(name, {}))]
    for _ in range(40):  # three random in-range settings the scene accepts
        if len(cases) == 4:
            break
        given = dict(BASE.get(name, {}))
        drawable = [p for p in exp.params if p.choices or p.kind is bool or isinstance(p.default, (int, float))]
        for i in rng.choice(len(drawable), size=min(3, len(drawable)), replace=False):
            given[drawable[i].name] = _draw_in_range(drawable[i], rng)
        try:
            runs.build(exp, exp.resolve(given))
        except InputError:
            continue
        cases.append(given)
    checked = 0
    for k, given in enumerate(cases):
        try:
            deck = generate(exp, given, tmp_path / f"d{k}")
        except InputError as exc:  # an in-range combination the scene refuses (e.g. a box too small): fine
            one_line(exc)
            continue
        if deck is None:  # a combination only the reference engine runs
            continue
        _zero_steps(deck / "deck.in")
        p = subprocess.run(["liggghts", "-in", "deck.in", "-log", "log.zero"], cwd=deck, capture_output=True,
                           text=True, timeout=120)
        errors = [ln for ln in (p.stdout + p.stderr).splitlines() if "ERROR" in ln]
        assert p.returncode == 0 and not errors, (name, given, errors or p.stderr[-500:])
        checked += 1
    assert checked >= 2, f"{name}: only {checked} of {len(cases)} in-range settings gave a deck"


def _draw_in_range(p, rng) -> str:
    """A value inside ``p``'s range near its default, as text (numpy's generator: no hypothesis outside tests)."""
    if p.choices:
        return str(rng.choice(p.choices))
    if p.kind is bool:
        return str(bool(rng.integers(2))).lower()
    if p.kind is str or p.default is None or not isinstance(p.default, (int, float)):
        return str(p.default) if p.default is not None else ""
    lo = -math.inf if p.lo is None else p.lo
    hi = math.inf if p.hi is None else p.hi
    v = min(max((p.default or 1.0) * 10 ** rng.uniform(-0.5, 0.5), lo), hi)
    return str(int(round(v))) if p.kind is int else repr(float(v))
