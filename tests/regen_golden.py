"""Rewrite tests/golden/*.in from the current templates (see golden_cases.py)."""

import sys
from pathlib import Path

HERE = Path(__file__).resolve().parent
sys.path.insert(0, str(HERE))

from golden_cases import CASES, render  # noqa: E402

for name, exp, overrides, sub in CASES:
    (HERE / "golden" / name).write_text(render(exp, overrides, sub))
    print("wrote", HERE / "golden" / name)
