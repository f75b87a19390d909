"""Every parameter that takes a path refuses a bad one in one line naming the parameter, exit code 2, and
writes nothing: a missing path, a directory where a file is wanted (or a file where a run directory is), an
empty file, a truncated HDF5 file, a file that is not what it should be, a run of the wrong experiment, an
unfinished run."""

import shutil
from pathlib import Path

import h5py
import pytest

from demwf.cli import main


@pytest.fixture(scope="module")
def files(tmp_path_factory):
    """The bad inputs, made from one finished pair-tensile run."""
    d = tmp_path_factory.mktemp("bad")
    assert main(["run", "pair-tensile", "--engine", "reference", "--runs", str(d / "runs"), "--json"]) == 0
    (run,) = [p for p in (d / "runs" / "pair-tensile").iterdir() if p.is_dir()]  # (beside it: its lock file)
    f = {"run_of_pair_tensile": run, "missing": d / "nowhere", "empty_dir": d / "empty_dir",
         "empty_file": d / "empty.h5", "text": d / "text.txt", "binary": d / "binary.toml"}
    f["empty_dir"].mkdir()
    f["empty_file"].write_bytes(b"")
    f["text"].write_text("this is not a table\nnor a result\n")
    f["binary"].write_bytes(bytes(range(256)) * 8)
    f["truncated_h5"] = d / "truncated.h5"
    f["truncated_h5"].write_bytes((run / "result.h5").read_bytes()[:400])
    f["truncated_run"] = d / "truncated_run"
    shutil.copytree(run, f["truncated_run"])
    (f["truncated_run"] / "result.h5").write_bytes((run / "result.h5").read_bytes()[:400])
    (f["truncated_run"] / "summary.json").write_text('{"experiment": "pair-te')
    f["unfinished"] = run.parent / f"{run.name}.failed-20261222-1"
    shutil.copytree(run, f["unfinished"])
    f["incomplete"] = d / "incomplete"
    shutil.copytree(run, f["incomplete"])
    with h5py.File(f["incomplete"] / "result.h5", "r+") as h5:
        h5.attrs["complete"] = False
    return f


def _scene_with(tmp, particles: str) -> str:
    """A scene file whose particles come from ``particles`` (a TOML inline table)."""
    p = tmp / "scene.toml"
    p.write_text(f"""name = "bad-source"
particles = {particles}
materials = [{{name = "m", shear_modulus = 1e9, poisson = 0.3, density = 2500.0}}]
box = {{lo = [0, 0, 0], hi = [1e-3, 1e-3, 1e-3]}}
timestep = {{value = 1e-8}}
stages = [{{name = "run", steps = 10}}]
""")
    return str(p)


#: parameter -> (how the command line takes it, the bad kinds tried)
CASES = {
    "specimen": (lambda f, t, x: ["run", "bend-3pt", "--engine", "reference", "--set", f"specimen={x}"],
                 ["missing", "empty_dir", "empty_file", "text", "truncated_h5", "truncated_run",
                  "run_of_pair_tensile", "unfinished", "incomplete"]),
    "particles.file": (lambda f, t, x: ["run", _scene_with(t, f'{{file = "{x}"}}'), "--engine", "reference"],
                       ["missing", "empty_dir", "empty_file", "text", "binary", "truncated_h5"]),
    "particles.specimen": (lambda f, t, x: ["run", _scene_with(t, f'{{specimen = "{x}"}}'), "--engine",
                                            "reference"],
                           ["missing", "empty_dir", "text", "truncated_h5", "truncated_run", "unfinished",
                            "incomplete"]),
    "scene file": (lambda f, t, x: ["run", str(x), "--engine", "reference"],
                   ["missing_toml", "empty_dir", "empty_toml", "binary", "text_toml", "truncated_json"]),
    "FILE": (lambda f, t, x: ["analyse", "indentation", str(x), "--radius", "1e-3", "--width", "1e-3"],
             ["missing", "empty_dir", "empty_file", "text", "binary", "truncated_h5"]),
    "RUN_DIR (show)": (lambda f, t, x: ["show", str(x)],
                       ["missing", "empty_dir", "text", "binary", "truncated_run", "unfinished"]),
    "RUN_DIR (export)": (lambda f, t, x: ["export", "vtk", str(x)],
                         ["missing", "empty_dir", "text", "truncated_h5", "truncated_run", "unfinished",
                          "incomplete"]),
}
#: the name each parameter's message starts with
NAMED = {"specimen": "specimen", "particles.file": "particles", "particles.specimen": "particles.specimen",
         "scene file": "scene", "FILE": "FILE", "RUN_DIR (show)": "RUN_DIR", "RUN_DIR (export)": "RUN_DIR"}


def _path(files, tmp, kind) -> Path:
    if kind in files:
        return files[kind]
    extra = {"missing_toml": tmp / "none.toml", "empty_toml": tmp / "empty.toml", "text_toml": tmp / "t.toml",
             "truncated_json": tmp / "t.json"}
    p = extra[kind]
    if kind == "empty_toml":
        p.write_text("")
    elif kind == "text_toml":
        p.write_text("this = is not [toml\n")
    elif kind == "truncated_json":
        p.write_text('{"name": "x", "particles": [')
    return p


def _tree(root: Path) -> set:
    return {p.relative_to(root) for p in root.rglob("*")}


@pytest.mark.parametrize("param,kind", [(p, k) for p, (_, kinds) in CASES.items() for k in kinds])
def test_bad_path_is_one_line_exit_2_and_writes_nothing(param, kind, files, tmp_path, capsys, monkeypatch):
    work = tmp_path / "work"
    work.mkdir()
    monkeypatch.chdir(work)
    bad = _path(files, tmp_path, kind)
    argv = CASES[param][0](files, tmp_path, bad)
    before = _tree(tmp_path), _tree(files["run_of_pair_tensile"].parents[2])
    rc = main(argv)
    err = capsys.readouterr().err.strip()
    assert rc == 2, (argv, err)
    assert err.startswith("demwf: error: ") and "\n" not in err and "Traceback" not in err, err
    assert err.removeprefix("demwf: error: ").startswith(NAMED[param]), err
    assert (_tree(tmp_path), _tree(files["run_of_pair_tensile"].parents[2])) == before  # nothing written


@pytest.mark.parametrize("recipe", [[], {}, 3, None])
def test_a_recipe_that_is_not_a_name_is_one_line(recipe, tmp_path):
    """Found by the fuzzer (2026-12-23): ``particles.recipe = []`` raised TypeError (unhashable) from deep
    inside instead of naming the field."""
    from demwf.errors import InputError
    from demwf.specimens.sources import from_source

    with pytest.raises(InputError, match=r"particles.recipe = .*: allowed values"):
        from_source({"recipe": recipe, "nx": 2}, tmp_path)
