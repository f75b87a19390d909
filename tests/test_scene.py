"""Scene validation, serialisation and hashing."""

import json
import subprocess
import sys

import pytest

from demwf import InputError, Scene, experiments
from demwf.specimens.sources import load_scene


def _scene():
    exp = experiments.get("pair-tensile")
    return exp.build_scene(exp.resolve())


def _scene_dict():
    """The default pair-tensile scene as plain data, its two particles inline."""
    s = _scene()
    d = s.header()
    P = s.particles
    d["particles"] = [{"id": int(P.id[k]), "position": P.position[k].tolist(), "radius": float(P.radius[k]),
                       "velocity": P.velocity[k].tolist(), "group": P.group_names[P.group[k]]} for k in range(len(P))]
    return d


def test_json_round_trip_and_hash_stable(tmp_path):
    s = Scene.from_dict(_scene_dict())
    assert s == _scene() and s.digest() == _scene().digest()
    again = Scene.from_json(s.to_json(), particles=s.particles)
    assert again == s
    s.save(tmp_path)
    assert load_scene(tmp_path) == s and load_scene(tmp_path / "scene.json") == s
    assert again.digest() == s.digest()
    code = ("from demwf import experiments; e = experiments.get('pair-tensile'); "
            "print(e.build_scene(e.resolve()).digest())")
    other = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True).stdout.strip()
    assert other == s.digest()


def test_hash_changes_with_content():
    d = _scene_dict()
    base = Scene.from_dict(d).digest()
    d["interactions"]["friction"] = [[0.3]]
    assert Scene.from_dict(d).digest() != base
    assert Scene.from_dict(_scene_dict()).digest(extra={"engine": "x"}) != base


TOML_SCENE = """
name = "drop"
experiment = "user"
gravity = [0.0, 0.0, -9.81]

[[materials]]
name = "TiO2"
shear_modulus = 9e7
poisson = 0.28
density = 4240.0

[[particles]]
id = 1
position = [0.0, 0.0, 2e-4]
radius = 1e-4

[interactions]
restitution = [[0.5]]
friction = [[0.2]]

[box]
lo = [-1e-3, -1e-3, 0.0]
hi = [1e-3, 1e-3, 1e-3]

[timestep]
rayleigh_fraction = 0.2

[[stages]]
name = "fall"
steps = 1000
"""


def test_toml_user_file(tmp_path):
    path = tmp_path / "scene.toml"
    path.write_text(TOML_SCENE)
    s = load_scene(path)
    assert s.particles.radius[0] == 1e-4 and s.materials[0].G == 9e7
    assert Scene.from_json(s.to_json(), particles=s.particles) == s


@pytest.mark.parametrize("path, value, words", [
    (("particles", 0, "radius"), -1e-6, ["particles row 0 (id 1)", "radius = -1e-06", "(0, inf) m"]),
    (("particles", 0, "radius"), 0.0, ["particles row 0 (id 1)", "radius = 0", "(0, inf) m"]),
    (("materials", 0, "poisson"), 0.5, ["materials.0.poisson", "less than 0.5"]),
    (("materials", 0, "poisson"), -1.0, ["materials.0.poisson", "greater than -1"]),
    (("interactions", "cohesion_energy_density"), [[-1.0]], ["cohesion_energy_density", "[0, inf)"]),
    (("interactions", "restitution"), [[1.5]], ["restitution", "(0, 1]"]),
    (("timestep", "rayleigh_fraction"), 1.5, ["timestep", "Rayleigh", "allowed range"]),
    (("stages", 0, "cohesion_energy_density"), [[1.0, 2.0]], ["stages[", "cohesion_energy_density", "1x1 matrix"]),
    (("stages", 0, "cohesion_energy_density"), [[-1.0]], ["stages[", "[0][0] = -1.0", "[0, inf) J/m^3"]),
    (("stages", 0, "viscous_damping"), -1.0, ["viscous_damping", "greater than or equal to 0"]),
])
def test_validation_names_field_and_range(path, value, words):
    d = _scene_dict()
    obj = d
    for key in path[:-1]:
        obj = obj[key]
    obj[path[-1]] = value
    with pytest.raises(InputError) as exc:
        Scene.from_dict(d)
    msg = str(exc.value)
    assert "\n" not in msg
    for w in words:
        assert w in msg


def test_dt_above_rayleigh_allowed_only_when_asked():
    d = _scene_dict()
    d["timestep"] = {"rayleigh_fraction": 14.0, "allow_above_rayleigh": True}
    s = Scene.from_dict(d)
    assert s.dt == pytest.approx(14 * s.rayleigh_step)


def test_unknown_field_rejected():
    d = _scene_dict()
    d["particles"][0]["radiuss"] = 1.0
    with pytest.raises(InputError, match="unknown field 'radiuss'"):
        Scene.from_dict(d)


def test_fields_added_later_leave_old_hashes_alone():
    """A scene that uses no bond, stage force, prescribed spin or bond probe has the header (and the hash, so
    the finished runs and specimens) it had before those fields existed: pair-tensile's default scene hashed
    04b403277c8b23fd on the reference engine with demwf at commit 6dcdcbd."""
    from demwf import engines, experiments
    from demwf.engines import RunOptions
    from demwf.workflows import runs

    exp = experiments.get("pair-tensile")
    p = exp.resolve({})
    sc = runs.build(exp, p)
    text = json.dumps(sc.header())
    for key in ("bond_model", "forces", "angular_velocity", "bond_probes"):
        assert key not in text
    digest = runs.scene_digest(sc, engines.get("reference"), RunOptions(template=exp.template),
                               {k: p[k] for k in exp.analysis_params})
    assert digest == "04b403277c8b23fd"
