"""VTK export for ParaView: particles with radius, velocity, force per frame and the tool meshes, as .pvd series."""

import os
import subprocess
import sys
import xml.etree.ElementTree as ET
from pathlib import Path

from demwf import Result
from demwf.scene.meshes import for_wall
from demwf.specimens.sources import load_scene

EXAMPLE = Path(__file__).resolve().parents[1] / "examples" / "cylinder_press.toml"


def header(path):
    """The XML part of a .vtu file (pyevtk appends the arrays as raw binary after it)."""
    text = path.read_bytes().split(b"<AppendedData")[0].decode()
    return ET.fromstring(text + "</VTKFile>")


def test_export_vtk(tmp_path):
    sets = ["--set", "stages.0.steps=100", "--set", "stages.1.steps=10", "--set", "stages.2.steps=100",
            "--set", "stages.2.particles_every=50"]
    p = subprocess.run([sys.executable, "-m", "demwf.cli", "run", str(EXAMPLE), "--engine", "reference", *sets,
                        "--runs", str(tmp_path / "runs"), "--vtk", "--json"], capture_output=True, text=True,
                       env=dict(os.environ))
    assert p.returncode == 0, p.stderr
    run = next(p for p in (tmp_path / "runs" / "user").iterdir() if p.is_dir())
    res = Result(run)
    vtk = run / "vtk"
    series = ET.parse(vtk / "particles.pvd").getroot().findall(".//DataSet")
    assert len(series) == res.n_frames == 4  # ends of stages 0 and 1 (steps 100, 110), then steps 150 and 200
    first = header(vtk / series[0].get("file"))
    piece = first.find(".//Piece")
    assert int(piece.get("NumberOfPoints")) == 240
    names = {a.get("Name") for a in first.findall(".//PointData/DataArray")}
    assert {"radius", "velocity", "force", "omega", "id", "type"} <= names
    tool = header(vtk / ET.parse(vtk / "tool.pvd").getroot().find(".//DataSet").get("file"))
    scene = load_scene(run)
    assert int(tool.find(".//Piece").get("NumberOfCells")) == len(for_wall(scene, scene.walls[1]))
    # a directory that is no run cannot be exported: one line, exit 2
    p = subprocess.run([sys.executable, "-m", "demwf.cli", "export", "vtk", str(tmp_path)], capture_output=True,
                       text=True)
    assert p.returncode == 2 and "not a run directory" in p.stderr and len(p.stderr.strip().splitlines()) == 1
