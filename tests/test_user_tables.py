"""``demwf analyse`` on records as users have them: spikes, signs, holds, noise, NaN rows, wrong units.

A synthetic cylinder-indentation record with known answers (elastic stiffness
2e4 N/m to 0.1 mm, then 5e3 N/m, peak at 0.3 mm, a power-law unloading) is
damaged one way at a time; each is read as intended or refused in one line
with exit 2 and nothing written.
"""

import json

import numpy as np
import pytest

from demwf.cli import main

R, W = 2e-3, 1e-3


def record():
    h = np.concatenate([np.linspace(0, 3e-4, 300), np.full(20, 3e-4), np.linspace(3e-4, 2.5e-4, 100)])
    F = np.where(h < 1e-4, 2e4 * h, 2.0 + 5e3 * (h - 1e-4))
    F[300:320] = F[299]
    F[320:] = F[299] * ((h[320:] - 2.5e-4) / 5e-5) ** 1.5
    return h, F


PEAK = 2.0 + 5e3 * 2e-4  # N, at 0.3 mm


def analyse(tmp_path, capsys, h, F, *extra, kind="indentation", name="rec.csv"):
    path = tmp_path / name
    path.write_text("depth,force\n" + "\n".join(f"{a!r},{b!r}" for a, b in zip(map(float, h), map(float, F))))
    args = ["--radius", str(R), "--width", str(W)] if kind == "indentation" else []
    code = main(["analyse", kind, str(path), *args, "--json", *extra])
    out, err = capsys.readouterr()
    return code, (json.loads(out) if code == 0 else None), err, path.with_name(f"{path.stem}-{kind}")


def test_a_negative_spike_at_the_end_is_not_the_peak(tmp_path, capsys):
    h, F = record()
    F[-1] = -4.6e-3  # a LIGGGHTS record whose unloading ends in a -4.6 mN spike
    code, s, err, _ = analyse(tmp_path, capsys, h, F)
    assert code == 0, err
    assert s["max_force"] == pytest.approx(PEAK) and s["max_depth"] == pytest.approx(3e-4)


def test_a_spike_while_loading_is_the_peak_load_it_is(tmp_path, capsys):
    h, F = record()
    F[150] = 10.0  # a positive spike while loading: the largest load the record holds
    code, s, err, _ = analyse(tmp_path, capsys, h, F)
    assert code == 0, err
    assert s["max_force"] == 10.0 and s["force_at_max_depth"] == pytest.approx(PEAK)


def test_pushes_counted_negative_are_refused_with_the_fix(tmp_path, capsys):
    h, F = record()
    code, s, err, out = analyse(tmp_path, capsys, h, -F)
    assert code == 2 and err.count("\n") == 1 and "force is negative while loading" in err
    assert "--force-scale" in err and not out.exists()
    code, s, err, _ = analyse(tmp_path, capsys, h, -F, "--force-scale", "-1", name="flipped.csv")
    assert code == 0 and s["indentation_stiffness"] == pytest.approx(2e4, rel=0.01)


def test_noisy_unsorted_and_repeated_depths_are_read_in_time_order(tmp_path, capsys):
    h, F = record()
    rng = np.random.default_rng(1)
    h2 = h + rng.normal(0, 2e-8, h.size)  # depth noise: the loading is not monotonic sample to sample
    h2[300:320] = h2.max() + 1e-9  # the hold, repeated depths at the top
    code, s, err, _ = analyse(tmp_path, capsys, h2, F)
    assert code == 0, err
    assert s["indentation_stiffness"] == pytest.approx(2e4, rel=0.02)
    assert s["max_force"] == pytest.approx(PEAK, rel=1e-3)


@pytest.mark.parametrize("bad", ["nan", "inf"])
def test_a_row_that_is_not_a_finite_number_is_named(tmp_path, capsys, bad):
    h, F = record()
    path = tmp_path / "rec.txt"  # a number table (LIGGGHTS fix print), where nan would parse as a number
    path.write_text("\n".join(f"{a!r} {b!r}" for a, b in zip(map(float, h), map(float, F))).replace(
        f"{float(F[10])!r}", bad, 1) + "\n")
    code = main(["analyse", "indentation", str(path), "--radius", str(R), "--width", str(W)])
    err = capsys.readouterr().err
    assert code == 2 and err.count("\n") == 1 and "data row 11 column 1 (force): not a finite number" in err
    assert not (tmp_path / "rec-indentation").exists()


def test_depths_in_the_wrong_unit_are_refused(tmp_path, capsys):
    h, F = record()
    code, s, err, out = analyse(tmp_path, capsys, h * 1e3, F)  # mm written where m was expected
    assert code == 2 and err.count("\n") == 1 and "exceeds the indenter radius" in err and "--depth-scale" in err
    assert not out.exists()
    code, s, err, _ = analyse(tmp_path, capsys, h * 1e3, F, "--depth-scale", "1e-3", name="mm.csv")
    assert code == 0 and s["indentation_stiffness"] == pytest.approx(2e4, rel=0.01)


def test_bending_deflections_beyond_half_the_span_are_refused(tmp_path, capsys):
    d = np.concatenate([np.linspace(0, 2e-6, 200), np.linspace(2e-6, 1.5e-6, 50)])
    F = np.where(np.arange(250) < 200, 1e3 * d, 1e3 * 2e-6 * (d - 1.5e-6) / 5e-7)
    path = tmp_path / "bend.csv"
    path.write_text("deflection,force\n" + "\n".join(f"{a!r},{b!r}" for a, b in zip(map(float, d * 1e6), map(float, F))))  # um as m
    code = main(["analyse", "bending", str(path), "--span", "4e-5", "--width", "1e-5", "--height", "1e-5"])
    err = capsys.readouterr().err
    assert code == 2 and "exceeds the half span" in err and "--deflection-scale" in err
