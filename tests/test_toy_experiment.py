"""Adding an experiment touches only its own module: a toy one, defined here and registered, is offered by the
command line's list, params, run, show and chart like the built-in ones."""

import json

import numpy as np
import pytest

from demwf import experiments, plotting
from demwf.cli import main
from demwf.experiments import Chart, Experiment, Param
from demwf.specimens.beds import lattice


def build_scene(p):
    return lattice(8, steps=p["steps"], every=max(1, p["steps"] // 5))


def analyse(result, p):
    z = result.final["position"][:, 2]
    return {"toy_mean_height": float(np.mean(z)), "toy_top": float(np.max(z))}


def plot(result, summary, p, out_dir):
    fig, ax = plotting.figure("toy", "step", "height [um]")
    ax.plot(result.step, result.step * 0 + summary["toy_mean_height"] * 1e6)
    return [plotting.save(fig, out_dir / "toy.png")]


TOY = Experiment(
    name="toy-bed",
    title="a toy: eight spheres resting on the floor",
    params=(Param("steps", 20, "-", "steps to run", kind=int, lo=1, lo_open=False),),
    build_scene=build_scene,
    analyse=analyse,
    plot=plot,
    shown=(("toy_mean_height", "m"), ("toy_top", "m")),
    chart=Chart("steps", ("10", "20"), ("toy_mean_height",)),
)


@pytest.fixture
def toy():
    experiments.register(TOY)
    yield TOY
    experiments._REGISTRY.pop(TOY.name, None)


def test_the_cli_offers_a_registered_toy_experiment(toy, tmp_path, capsys, monkeypatch):
    monkeypatch.chdir(tmp_path)
    assert main(["list"]) == 0
    assert "toy-bed        a toy: eight spheres" in capsys.readouterr().out
    assert main(["params", "toy-bed"]) == 0
    assert "steps" in capsys.readouterr().out
    assert main(["run", "toy-bed", "--engine", "reference", "--runs", "r"]) == 0
    out = capsys.readouterr().out
    assert "toy_mean_height" in out and " m" in out.split("toy_mean_height")[1].splitlines()[0]
    (run_dir,) = [p for p in (tmp_path / "r" / "toy-bed").iterdir() if p.is_dir()]
    assert (run_dir / "toy.png").is_file()
    assert main(["show", str(run_dir), "--json"]) == 0
    s = json.loads(capsys.readouterr().out)
    assert s["experiment"] == "toy-bed" and s["toy_mean_height"] > 0
    assert main(["chart", "speed-accuracy", "toy-bed", "--runs", "r", "-o", "chart"]) == 0
    assert "chart:" in capsys.readouterr().out
    assert list((tmp_path / "chart").glob("speed-accuracy-toy-bed-steps.png"))


def test_an_unregistered_experiment_is_refused_in_one_line(tmp_path, capsys):
    assert main(["run", "toy-bed", "--engine", "reference", "--runs", str(tmp_path)]) == 2
    err = capsys.readouterr().err.strip()
    assert err.startswith("demwf: error: unknown experiment 'toy-bed'") and "\n" not in err
