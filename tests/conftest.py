"""Shared fixtures: a runs root per test, the CLI environment (helpers for running scenes: tests/helpers.py)."""

import os
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
# the demwf console script lives next to the interpreter running the tests
BIN = Path(sys.executable).parent


@pytest.fixture
def runs_root(tmp_path):
    return tmp_path / "runs"


@pytest.fixture
def cli_env():
    env = dict(os.environ)
    env["PATH"] = f"{BIN}{os.pathsep}{env.get('PATH', '')}"
    return env


#: the slowest test files, seconds on 2 cores with a cold Numba cache (a fresh clone's .ci/run, 2026-12-24,
#: --durations=0 summed per file).  pytest-xdist (--dist loadfile --no-loadscope-reorder) hands files out in
#: collection order, so the longest go first and the two workers end together; the rest keep their order.
SLOW_FILES = {"test_beam.py": 260, "test_sweep.py": 130, "test_sweep_faults.py": 85, "test_indent_bed.py": 67,
              "test_rundirs.py": 60, "test_cli.py": 44, "test_wheel.py": 40, "test_fuzz.py": 34,
              "test_bulk_calibration.py": 34, "test_bed.py": 33, "test_bad_files.py": 32, "test_streaming.py": 27,
              "test_beam_bonds.py": 27, "test_sweeps.py": 27, "test_liggghts_pair.py": 26, "test_impact.py": 20}


def pytest_collection_modifyitems(config, items):
    items.sort(key=lambda item: -SLOW_FILES.get(Path(str(item.fspath)).name, 0))  # stable: order kept within
