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
