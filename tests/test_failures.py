"""Failed, interrupted and timed-out runs keep their files and never look complete."""

import stat

import h5py
import numpy as np
import pytest

from demwf import EngineError, Result, Scene, experiments
from demwf.engines import RunOptions
from demwf.engines.liggghts import engine as liggghts
from demwf.results.result import ResultWriter
from demwf.workflows import runs

SUB = 0.06


def _exp():
    exp = experiments.get("pair-tensile")
    return exp, exp.resolve()


def test_lost_atoms_is_detected_and_deck_kept(tmp_path):
    s = Scene.from_dict({
        "name": "escape", "experiment": "user",
        "materials": [{"shear_modulus": 9e7, "poisson": 0.28, "density": 4240.0}],
        "particles": [{"id": 1, "position": [0, 0, 0], "radius": 1e-4, "velocity": [50.0, 0, 0]}],
        "interactions": {"restitution": [[0.5]], "friction": [[0.2]]},
        "box": {"lo": [-1e-3, -1e-3, -1e-3], "hi": [1e-3, 1e-3, 1e-3]},
        "timestep": {"value": 1e-6}, "stages": [{"name": "fly", "steps": 200}],
        "output": {"every": 50},
    })
    with pytest.raises(EngineError, match="Lost atoms|lost atoms"):
        runs.execute(s, "liggghts", tmp_path)
    assert (tmp_path / "deck.in").exists() and (tmp_path / "screen.txt").exists()


def test_failed_run_renamed_with_deck_log_and_reason(tmp_path, monkeypatch):
    fake = tmp_path / "fake-liggghts"
    fake.write_text("#!/bin/sh\necho 'LIGGGHTS (Version LIGGGHTS-PUBLIC 3.8.0, fake)'\n"
                    "echo 'ERROR: Illegal fix move command (fake)'\nexit 1\n")
    fake.chmod(fake.stat().st_mode | stat.S_IEXEC)
    monkeypatch.setenv("DEMWF_LIGGGHTS", str(fake))
    exp, p = _exp()
    root = tmp_path / "runs"
    with pytest.raises(EngineError, match=r"LIGGGHTS failed: ERROR: Illegal fix move command \(fake\).*kept in"):
        runs.run_experiment(exp, p, root=root, options=RunOptions(substitute_restitution=SUB, progress=False))
    (failed,) = (root / "pair-tensile").glob("*.failed-*")
    assert (failed / "deck.in").exists() and (failed / "screen.txt").exists()
    assert "Illegal fix move" in (failed / "error.txt").read_text()
    assert not [d for d in (root / "pair-tensile").iterdir() if "." not in d.name]


def test_timeout(tmp_path):
    exp, p = _exp()
    p["velocity"] = 1e-7  # 1000x more steps than the default
    with pytest.raises(EngineError, match="time limit of 0.2 s"):
        runs.run_experiment(exp, p, root=tmp_path, options=RunOptions(substitute_restitution=SUB, timeout=0.2, progress=False))
    (failed,) = (tmp_path / "pair-tensile").glob("*.failed-*")
    assert (failed / "deck.in").exists()


def test_interrupted_run_is_set_aside_not_reused(tmp_path, monkeypatch):
    exp, p = _exp()

    def interrupted(*a, **k):
        raise KeyboardInterrupt

    monkeypatch.setattr(liggghts._Stream, "finish", interrupted)
    with pytest.raises(KeyboardInterrupt):
        runs.run_experiment(exp, p, root=tmp_path, options=RunOptions(substitute_restitution=SUB, progress=False))
    (kept,) = (tmp_path / "pair-tensile").glob("*.interrupted-*")
    assert not (kept / "result.h5").exists()
    monkeypatch.undo()
    out = runs.run_experiment(exp, p, root=tmp_path, options=RunOptions(substitute_restitution=SUB, progress=False))
    assert not out.reused and (out.path / "result.h5").exists()


def test_result_written_atomically(tmp_path):
    exp, p = _exp()
    scene = exp.build_scene(p)
    meta = {"engine": "test", "wall_time": 0.0}
    ids = scene.particles.id
    state = {q: np.zeros((2, 3)) + 1.0 for q in ("position", "velocity", "omega", "force")}
    probes = {"lower": {q: v[0] for q, v in state.items()}, "upper": {q: v[1] for q, v in state.items()}}
    with pytest.raises(KeyboardInterrupt):
        with ResultWriter(tmp_path / "result.h5", scene, scene.masses) as w:
            w.sample_probes(0, 0, probes, {})
            raise KeyboardInterrupt  # the run dies half-way
    assert not (tmp_path / "result.h5").exists()
    assert (tmp_path / "result.h5.part").exists()
    with pytest.raises(ValueError, match="incomplete"):
        Result(tmp_path / "result.h5.part")
    with ResultWriter(tmp_path / "result.h5", scene, scene.masses) as w:
        for step in range(3):
            w.sample_probes(step, 0, probes, {})
        w.final(2, ids, state)
        w.close(meta)
    r = Result(tmp_path)
    assert r.probe("upper")["position"].shape == (3, 3) and r.metadata()["steps"] == 2
    with h5py.File(tmp_path / "result.h5", "a") as h5:
        h5.attrs["complete"] = False
    with pytest.raises(ValueError, match="incomplete"):
        Result(tmp_path)
