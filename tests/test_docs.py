"""The documentation builds (mkdocs --strict: no broken link, no missing page), and every registered experiment
has its reference page in the navigation."""

import subprocess
import sys
from pathlib import Path

from demwf import experiments

ROOT = Path(__file__).resolve().parents[1]


def test_mkdocs_builds_strict(tmp_path):
    p = subprocess.run([sys.executable, "-m", "mkdocs", "build", "--strict", "-q", "-d", str(tmp_path / "site")],
                       capture_output=True, text=True, cwd=ROOT)
    assert p.returncode == 0, p.stdout[-3000:] + p.stderr[-5000:]
    assert (tmp_path / "site" / "experiments" / "pair-tensile" / "index.html").is_file()
    cli = (tmp_path / "site" / "cli" / "index.html").read_text()
    assert "demwf run" in cli and "--substitute-restitution" in cli  # generated from the parser


def test_every_experiment_has_a_reference_page():
    nav = (ROOT / "mkdocs.yml").read_text()
    for name in experiments.names():
        page = ROOT / "docs" / "experiments" / f"{name}.md"
        assert page.is_file(), page
        assert f"experiments/{name}.md" in nav, name
        text = page.read_text()
        assert f"<!-- params: {name} -->" in text and "## Accuracy" in text and "## Limits" in text, name


def test_readme_is_a_front_page():
    lines = (ROOT / "README.md").read_text().splitlines()
    assert len(lines) < 150
    quick = "\n".join(lines).split("## Quick start", 1)[1].split("```sh", 1)[1].split("```", 1)[0]
    assert [ln.split("#")[0].strip() for ln in quick.strip().splitlines()] == ["./install.sh",
                                                                               ".venv/bin/python -m pytest -q"]
