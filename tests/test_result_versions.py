"""Result files of another schema version, corrupt or foreign HDF5 files: one line each (issue 29, item 6)."""

import shutil

import h5py
import pytest

import demwf
from demwf import Result, experiments
from demwf.engines import RunOptions
from demwf.errors import InputError
from demwf.results.result import SCHEMA_VERSION
from demwf.workflows import runs


@pytest.fixture(scope="module")
def finished(tmp_path_factory):
    exp = experiments.get("pair-tensile")
    root = tmp_path_factory.mktemp("runs")
    return runs.run_experiment(exp, exp.resolve(), "reference", root=root, options=RunOptions(progress=False)).path


def _copy(finished, tmp_path, change):
    d = tmp_path / "run"
    shutil.copytree(finished, d)
    change(d / "result.h5")
    return d


def _attr(name, value):
    def change(path):
        with h5py.File(path, "a") as h5:
            h5.attrs[name] = value
    return change


def _truncate(path):
    data = path.read_bytes()
    path.write_bytes(data[: len(data) // 3])


def _foreign(path):
    with h5py.File(path, "w") as h5:
        h5["x"] = [1.0, 2.0]


CASES = {
    "older": (_attr("schema_version", SCHEMA_VERSION - 1),
              rf"schema_version {SCHEMA_VERSION - 1}, written by an older demwf; this demwf reads schema_version "
              rf"{SCHEMA_VERSION} and has no migration from {SCHEMA_VERSION - 1}: run it again \(demwf run .*scene.json\)"),
    "newer": (_attr("schema_version", SCHEMA_VERSION + 1),
              rf"schema_version {SCHEMA_VERSION + 1}, written by a newer demwf; .* reads schema_version "
              rf"{SCHEMA_VERSION}: upgrade demwf"),
    "truncated": (_truncate, "not a readable HDF5 file"),
    "foreign HDF5": (_foreign, "is not a demwf result file"),
    "text": (lambda p: p.write_text("step,force\n0,1\n"), "not a readable HDF5 file"),
    "unfinished": (_attr("complete", False), "is incomplete"),
}


@pytest.mark.parametrize("case", CASES)
def test_one_line_per_kind(finished, tmp_path, case):
    change, match = CASES[case]
    d = _copy(finished, tmp_path, change)
    with pytest.raises(InputError, match=match) as info:
        demwf.load(d).result
    assert "\n" not in str(info.value)


def test_the_unchanged_copy_reads(finished, tmp_path):
    """The cases above fail because of their change, not because of the copy."""
    d = _copy(finished, tmp_path, lambda p: None)
    assert demwf.load(d).result.metadata()["steps"] > 0
    assert Result(d).attrs["schema_version"] == SCHEMA_VERSION
