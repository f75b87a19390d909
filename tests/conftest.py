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


#: the slowest test files, seconds on 2 cores with a cold Numba cache (a fresh clone's .ci/run, 2026-12-22,
#: --durations=0 summed per file).  pytest-xdist (--dist loadfile --no-loadscope-reorder) hands files out in
#: collection order, so the longest go first and the two workers end together; the rest keep their order.
SLOW_FILES = {"test_beam.py": 190, "test_wheel.py": 145, "test_bad_files.py": 135, "test_impact.py": 125,
              "test_sweep.py": 110, "test_indent_bed.py": 85, "test_rundirs.py": 80, "test_fuzz.py": 70,
              "test_sweep_faults.py": 130, "test_bed.py": 50, "test_sweeps.py": 50, "test_streaming.py": 40,
              "test_replicates.py": 45, "test_calibration.py": 40, "test_bench_small.py": 40, "test_engine_failures.py": 15}


def pytest_collection_modifyitems(config, items):
    items.sort(key=lambda item: -SLOW_FILES.get(Path(str(item.fspath)).name, 0))  # stable: order kept within
