"""The package's layers: import-linter's contracts (pyproject.toml) hold, a planted upward import breaks them,
and the README's layout table names the packages that exist."""

import re
import shutil
import subprocess
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
LINT = [sys.executable, "-c", "import sys; from importlinter.cli import lint_imports_command as c; sys.exit(c())"]


def _lint(cwd, config=None):
    return subprocess.run(LINT + ([config] if config else []), capture_output=True, text=True, cwd=cwd)


def test_contracts_are_kept():
    p = _lint(ROOT)
    assert p.returncode == 0, p.stdout[-3000:] + p.stderr[-2000:]
    assert "3 kept, 0 broken" in p.stdout


def test_a_planted_upward_import_breaks_the_layers_and_makes_a_circle(tmp_path):
    # a copy of the package with one upward import: the scene importing the command line
    for d in ("demwf", "engine"):
        shutil.copytree(ROOT / d, tmp_path / d, ignore=shutil.ignore_patterns("__pycache__", "*.nb?"))
    (tmp_path / "demwf_engine").symlink_to(tmp_path / "engine")
    model = tmp_path / "demwf" / "scene" / "model.py"
    model.write_text(model.read_text() + "\nfrom demwf.cli import main  # planted\n")
    config = (ROOT / "pyproject.toml").read_text()
    (tmp_path / "pyproject.toml").write_text(config)
    env_path = f"{tmp_path}"
    p = subprocess.run(LINT, capture_output=True, text=True, cwd=tmp_path,
                       env={"PYTHONPATH": env_path, "PATH": "/usr/bin:/bin"})
    assert p.returncode == 1, p.stdout + p.stderr
    assert "demwf.scene is not allowed to import demwf.cli" in p.stdout
    assert "demwf.scene.model -> demwf.cli" in p.stdout


def test_readme_layout_names_every_package_and_only_those():
    text = (ROOT / "README.md").read_text()
    section = text.split("## Layout", 1)[1].split("\n## ", 1)[0]
    first_cells = [line.split("|")[1] for line in section.splitlines() if line.startswith("| `")]
    named = {n.rstrip("/") for cell in first_cells for n in re.findall(r"`([^`]+)`", cell)}
    for n in named:
        assert (ROOT / n).exists(), f"README's layout names {n}, which is not in the tree"
    packages = {str(p.parent.relative_to(ROOT)) for p in (ROOT / "demwf").glob("*/__init__.py")}
    assert packages <= named, f"packages missing from the README's layout: {sorted(packages - named)}"
