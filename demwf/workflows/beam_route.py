"""The source's route to E4's beam: spheres inserted into the box while the cohesion ramps, for comparison.

The source filled a 50 x 10 x 10 um box from its far end under gravity
along -x with gamma = 1e6 J/m^3 until the box was full (627 spheres), then
raised gamma to 2e8, 2e9 and 1e10 J/m^3 while the insertion went on (729 in
all), then turned gravity to -z and removed the box.  ``form-beam`` instead
drops the final number of spheres as one loose column (demwf/experiments/
form_beam.py).  :func:`form` runs the source's sequence on LIGGGHTS (which
inserts: ``fix insert/rate/region``, demwf.engines.liggghts.insertion) with
form-beam's time compression: the forming gravity of form-beam (1e6 m/s^2,
not 9.81: a sphere falls 50 um in 10 us instead of 3 ms) and its time step.

Stages, in the closed box (a lid at x = ``length``; periodic along y for a
strip): ``fill`` at gamma = 1e6 J/m^3 for ``t_fill`` while up to ``batch`` spheres
are inserted every ``batch_every`` into the last ``insert_depth`` of the box,
long enough for the box to fill (the batches come back empty); ``gamma1-3``
(2e8, 2e9, 1e10 J/m^3, ``t_ramp`` each) while the insertion goes on into the
room the cohesion frees; ``land`` at 1e10 J/m^3 for ``t_land`` (the last
spheres arrive and stick).  LIGGGHTS inserts a sphere only where it overlaps
nothing, so the count is what fits (measured, as the source's 627 and 729
were), up to ``n`` in all.  Then form-beam's ``release``
stage (every wall moves away at ``open_speed`` under the viscous drag, E4's
gravity along -z) runs from the inserted state as an ordinary demwf run, on
either engine; its directory is a specimen for ``bend-3pt`` and holds
form-beam's summary (``summary.json``) and the insertion's figures
(``route.json``).
"""

from __future__ import annotations

import json
import time
from pathlib import Path

import numpy as np

from demwf import experiments
from demwf import engines
from demwf.engines import RunOptions
from demwf.engines.liggghts.insertion import insert
from demwf.errors import InputError
from demwf.scene.particles import ParticleTable
from demwf.specimens.beams import E4, PARTICLE, beam_scene, gamma_matrix
from demwf.workflows import runs

#: the source's box [m] and the insertion schedule at 1 um (form-beam's time compression)
ROUTE = {"length": 50e-6, "insert_depth": 10e-6, "t_fill": 50e-6, "t_ramp": 5e-6, "t_land": 10e-6,
         "batch_every": 1e-6, "batch": 40}


def scenes(p: dict, route: dict = ROUTE):
    """The closed-box scene that LIGGGHTS inserts into and the insertion's settings, for form-beam's
    parameters ``p`` (resolved: demwf.experiments.form_beam.resolved) and the schedule ``route`` [m, s]."""
    from demwf.experiments.form_beam import box_bounds, box_walls, ramp_stages

    r, W, H, L, dt = p["radius"], p["width"], p["height"], route["length"], p["dt"]
    per = bool(p["periodic_width"])
    if route["insert_depth"] < 2.2 * r or route["insert_depth"] > L:
        raise InputError(f"insert_depth = {route['insert_depth']:g} m: allowed range [{2.2 * r:g}, {L:g}] m")
    steps = lambda t: max(1, int(round(t / dt)))  # noqa: E731
    ramp = E4["gamma_ramp"]
    stages = ramp_stages("fill", steps(route["t_fill"]), steps(route["t_ramp"]))
    stages.append({"name": "land", "steps": steps(route["t_land"]), "cohesion_energy_density": gamma_matrix(ramp[-1])})
    lo, hi = box_bounds(L, W, H, per, 3 * r)
    # LIGGGHTS creates the spheres; the scene's one sphere only carries the radius and material
    one = ParticleTable(id=np.array([1]), type=np.array([PARTICLE]), radius=np.array([r]),
                        position=np.array([[0.5 * L, 0.5 * W, 0.5 * H]]))
    scene = beam_scene(f"beam-insert-seed{p['seed']}", one, lo, hi, stages, experiment="form-beam",
                       walls=box_walls(L, W, H, per, lid=True), gravity=[-p["gravity_form"], 0.0, 0.0],
                       restitution=p["restitution"], every=p["output_every"], gamma=ramp[0], dt=dt, periodic_y=per)
    every = steps(route["batch_every"])
    settings = {"n": int(p["n"]), "rate": route["batch"] / (every * dt), "every": every, "seed": int(p["seed"]),
                "region": (L - route["insert_depth"], L - 1.01 * r, 0.0, W, 0.0, H)}
    return scene, settings


def release_scene(p: dict, table: ParticleTable, route: dict = ROUTE):
    """form-beam's ``release`` stage from the inserted state ``table`` (the box with its lid opens)."""
    from demwf.experiments.form_beam import box_bounds, box_walls, release_stage

    r, W, H, L = p["radius"], p["width"], p["height"], route["length"]
    per = bool(p["periodic_width"])
    walls = box_walls(L, W, H, per, lid=True)
    stage = release_stage(p, walls)
    lo, hi = box_bounds(L, W, H, per, 3 * r + p["open_speed"] * stage["steps"] * p["dt"])
    return beam_scene(f"beam-insert-{len(table)}-seed{p['seed']}", table, lo, hi, [stage], experiment="form-beam",
                      walls=walls, gravity=[0.0, 0.0, -9.81], restitution=p["restitution"], every=p["output_every"],
                      dt=p["dt"], periodic_y=per, meta={"route": "insertion"})


def form(params: dict, out_dir, engine: str = engines.DEFAULT, route: dict = ROUTE,
         options: RunOptions = RunOptions(progress=False)) -> dict:
    """Form a beam by the source's route into the new directory ``out_dir``; returns form-beam's summary.

    Parameters
    ----------
    params : dict
        form-beam's parameters as text or values (``n``, ``seed``, ``periodic_width``, ...; the rest default).
    out_dir : Path
        Must not exist; ``insert/`` holds the LIGGGHTS insertion run, ``release/`` the specimen.
    engine : str
        Engine of the release stage (the insertion always runs on LIGGGHTS).
    route : dict
        The insertion schedule (:data:`ROUTE`: lengths [m], times [s]).
    """
    from demwf.experiments.form_beam import analyse, resolved

    out_dir = Path(out_dir)
    if out_dir.exists():
        raise InputError(f"out_dir = {str(out_dir)!r}: exists already (nothing is overwritten)")
    exp = experiments.get("form-beam")
    p = resolved(exp.resolve({k: str(v) for k, v in params.items()}))
    scene, ins = scenes(p, route)
    t0 = time.perf_counter()
    table, info = insert(scene, out_dir / "insert", n=ins["n"], rate=ins["rate"], region=ins["region"],
                         every=ins["every"], seed=ins["seed"], options=options)
    rel = out_dir / "release"
    rel.mkdir(parents=True)
    result = runs.execute(release_scene(p, table, route), engine, rel, options)
    summary = analyse(result, p)
    summary.update(route="insertion", n_inserted=info["n_inserted"], insert_wall_time=info["wall_time"],
                   release_wall_time=result.metadata()["wall_time"], wall_time=time.perf_counter() - t0)
    (rel / "summary.json").write_text(json.dumps({"experiment": "form-beam", "engine": engine, "parameters": p,
                                                  "summary": summary}, indent=1, default=float))
    (out_dir / "route.json").write_text(json.dumps({"route": route, "insertion": {**ins, **info}}, indent=1,
                                                   default=float))
    return summary


def main(argv=None) -> int:
    """``python -m demwf.workflows.beam_route OUT_DIR [--seed N] [--free] [--engine E]``: form one beam by the source's
    route and print its summary."""
    import argparse

    ap = argparse.ArgumentParser(prog="python -m demwf.workflows.beam_route", description=__doc__.splitlines()[0])
    ap.add_argument("out_dir")
    ap.add_argument("--seed", type=int, default=1)
    ap.add_argument("--n", type=int, default=1000, help="spheres to insert at most (default 1000: the count is what "
                    "fits; the source's was 729)")
    ap.add_argument("--free", action="store_true", help="side walls instead of a strip periodic along y")
    ap.add_argument("--engine", default=engines.DEFAULT, help="engine of the release stage")
    a = ap.parse_args(argv)
    s = form({"seed": a.seed, "n": a.n, "periodic_width": not a.free}, a.out_dir, engine=a.engine)
    print(json.dumps({k: v for k, v in s.items() if not isinstance(v, (list, dict))}, indent=1, default=float))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
