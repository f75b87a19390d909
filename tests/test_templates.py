"""Golden decks: the rendered text must equal tests/golden/* (regenerate: python tests/regen_golden.py)."""

import sys
from pathlib import Path

import jinja2
import pytest

HERE = Path(__file__).resolve().parent
sys.path.insert(0, str(HERE))
from golden_cases import CASES, render  # noqa: E402


@pytest.mark.parametrize("name, exp, overrides, sub", CASES, ids=[c[0] for c in CASES])
def test_golden_deck(name, exp, overrides, sub):
    expected = (HERE / "golden" / name).read_text()
    assert render(exp, overrides, sub) == expected, f"deck differs from tests/golden/{name}"


def test_strict_undefined():
    from demwf.engines.liggghts import deck as liggghts

    with pytest.raises(jinja2.UndefinedError):
        liggghts.render("pair_tensile.in.j2", {"scene_name": "x"})


def test_templates_hold_no_physics():
    # numbers in templates would be physics the Python side does not know about
    import re

    for path in (HERE.parent / "templates").glob("*.j2"):
        body = re.sub(r"\{#.*?#\}", "", path.read_text(), flags=re.S)
        body = re.sub(r"^#.*$", "", body, flags=re.M)
        assert not re.search(r"(?<![\w.])\d+\.\d+|\d+e[-+]?\d+", body), f"literal number in {path.name}"
