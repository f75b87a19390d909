"""Bending analyses recover known inputs from synthetic curves and particle sets (within 1 %, most exactly)."""

import math

import numpy as np
import pytest

from demwf.analysis import bending as bd
from demwf.specimens.recipes import lattice

L, W, H = 34e-6, 10e-6, 10e-6
E = 20e9


def euler_stiffness(E=E, l=L, w=W, h=H):
    return 4.0 * w * h**3 * E / l**3


def loading_curve(d, S, dy, S2):
    return np.where(d < dy, S * d, S * dy + S2 * (d - dy))


@pytest.mark.parametrize("noise", [0.0, 0.01])
def test_flexural_modulus_and_elastic_limit_recovered(noise):
    rng = np.random.default_rng(3)
    S = euler_stiffness()
    d = np.linspace(0, 2e-7, 400)
    F = loading_curve(d, S, 8e-8, 0.3 * S)
    F = F + noise * F.max() * rng.standard_normal(len(d))
    loading = np.ones(len(d), bool)
    out = bd.curve(d, F, L, W, H, loading, ~loading)
    assert out["flexural_modulus"] == pytest.approx(E, rel=0.01)
    assert out["elastic_limit_deflection"] == pytest.approx(8e-8, rel=0.01)
    assert out["elastic_limit_deflection_low"] <= 8e-8 * (1 + 1e-9) <= out["elastic_limit_deflection_high"] * (1 + 2e-9)
    assert out["elastic_limit_stress"] == pytest.approx(3 * L * S * 8e-8 / (2 * W * H * H), rel=0.01)
    assert out["n_load_drops"] == 0 and math.isnan(out["flexural_yield"]) and "no load drop" in out["first_drop_reason"]
    # what is read at the limit carries its interval: it holds the true values and is narrow on one sharp limit
    assert out["elastic_limit_stable"]
    for k, v in (("flexural_modulus", E), ("elastic_limit_stress", 3 * L * S * 8e-8 / (2 * W * H * H))):
        assert out[f"{k}_low"] <= out[k] <= out[f"{k}_high"]
        assert out[f"{k}_low"] <= v * 1.01 and out[f"{k}_high"] >= v * 0.99 and out[f"{k}_high"] < 1.05 * out[f"{k}_low"]


def test_an_ambiguous_limit_widens_the_flexural_modulus_interval():
    """Two kinks of near-equal weight: 80 % of the record puts the limit at the first, the whole at the second;
    the modulus interval holds both fits' moduli and the limit is flagged unstable."""
    S = euler_stiffness()
    d = np.linspace(0, 3e-7, 300)
    F = S * d - 0.4 * S * np.maximum(d - 0.6e-7, 0) - 0.47 * S * np.maximum(d - 2.2e-7, 0)
    loading = np.ones(len(d), bool)
    whole, part = bd.curve(d, F, L, W, H, loading, ~loading), bd.curve(d[d <= 2.4e-7], F[d <= 2.4e-7], L, W, H,
                                                                        loading[d <= 2.4e-7], ~loading[d <= 2.4e-7])
    assert whole["elastic_limit_deflection"] > 2e-7 and part["elastic_limit_deflection"] < 0.8e-7
    assert not whole["elastic_limit_stable"]
    for Ef in (whole["flexural_modulus"], part["flexural_modulus"]):
        assert whole["flexural_modulus_low"] <= Ef * (1 + 1e-9) and whole["flexural_modulus_high"] >= Ef * (1 - 1e-9)
    assert whole["flexural_modulus_high"] > 1.3 * whole["flexural_modulus_low"]


def test_timoshenko_inverts_the_shear_deflection():
    nu = 0.3
    G = E / (2 * (1 + nu))
    k = bd.shear_coefficient(nu)
    compliance = L**3 / (48 * E * W * H**3 / 12) + L / (4 * k * G * W * H)
    S = 1.0 / compliance
    assert bd.timoshenko_modulus(S, L, W, H, nu) == pytest.approx(E, rel=1e-12)
    assert bd.flexural_modulus(S, L, W, H) < 0.85 * E  # this beam is short: shear matters
    # slender beam: the two agree
    assert bd.timoshenko_modulus(S, 100 * L, W, H, nu) / bd.flexural_modulus(S, 100 * L, W, H) == pytest.approx(1.0, abs=1e-4)
    assert k == pytest.approx(10 * 1.3 / (12 + 3.3))


def planted(rng, noise, drops, n=3000, corr=0.0):
    """A loading curve with drops (deflection, fraction) planted, and (optionally correlated) noise."""
    S = euler_stiffness()
    d = np.linspace(0, 3e-7, n)
    F = S * d
    for dd, frac in drops:
        k = np.searchsorted(d, dd)
        F[k:] -= frac * F[k]
    e = rng.standard_normal(n)
    if corr:
        for i in range(1, n):
            e[i] = corr * e[i - 1] + math.sqrt(1 - corr * corr) * e[i]
    return d, F + noise * (S * d.max()) * e


@pytest.mark.parametrize("seed", range(5))
@pytest.mark.parametrize("corr", [0.0, 0.5])
def test_drop_detector_finds_planted_drops_without_false_ones(seed, corr):
    rng = np.random.default_rng(seed)
    plant = [(1.0e-7, 0.10), (1.6e-7, 0.15), (2.4e-7, 0.20)]
    d, F = planted(rng, 0.005, plant, corr=corr)
    found = bd.load_drops(d, F)["drops"]
    assert len(found) == 3
    for (dd, frac), f in zip(plant, found):
        assert f["deflection"] == pytest.approx(dd, rel=0.01)  # the last maximum: noise may put it a few samples early
        assert (f["force_before"] - f["force_after"]) / f["force_before"] == pytest.approx(frac, abs=0.03)
    # the same noise without drops: nothing found
    d, F = planted(np.random.default_rng(seed + 100), 0.005, [], corr=corr)
    assert bd.load_drops(d, F)["drops"] == []


def test_flexural_yield_at_first_drop():
    d, F = planted(np.random.default_rng(7), 0.002, [(1.2e-7, 0.3)])
    loading = np.ones(len(d), bool)
    out = bd.curve(d, F, L, W, H, loading, ~loading)
    assert out["n_load_drops"] == 1
    F1 = out["first_drop_force"]
    assert F1 == pytest.approx(euler_stiffness() * 1.2e-7, rel=0.01)
    assert out["flexural_yield"] == pytest.approx(3 * L * F1 / (2 * W * H * H), rel=1e-12)
    assert out["first_drop_deflection"] == pytest.approx(1.2e-7, rel=0.01)
    # from the first contact: the corrected value plus the fitted zero (no toe here: both agree)
    assert out["first_drop_deflection_contact"] == out["first_drop_deflection"] + out["toe_deflection"]
    assert abs(out["toe_deflection"]) < 2e-9


def test_residual_deflection_interpolated():
    d = np.linspace(3e-7, 0.0, 301)
    F = np.clip(2.0 * (d - 1.0e-7) / 2e-7, 0, None) * 1e-3
    assert bd.residual_deflection(d, F, threshold=0.01) == pytest.approx(1.0e-7 + 0.01 * 2e-7, rel=1e-9)
    assert math.isnan(bd.residual_deflection(d, F + 1e-3))


def beam(nx=25, ny=5, nz=5, r=1e-6):
    return lattice(nx, ny, nz, r, spacing=2 * r, origin=(r - 25e-6, r, r))


def test_geometry_of_a_lattice_beam():
    t = beam()
    g = bd.beam_geometry(t.position, t.radius, 0.0, L)
    assert g["beam_height"] == pytest.approx(10e-6, rel=1e-12)
    assert g["beam_width"] == pytest.approx(10e-6, rel=1e-12)
    assert g["beam_bottom"] == pytest.approx(0.0, abs=1e-18) and g["beam_top"] == pytest.approx(10e-6, rel=1e-12)
    # 5 layers 2 um apart: Var = 8 um^2 of the centres + r^2/5
    assert g["beam_height_second_moment"] == pytest.approx(math.sqrt(12 * 8.2) * 1e-6, rel=1e-12)
    assert g["beam_width_second_moment"] == pytest.approx(math.sqrt(12 * 8.2) * 1e-6, rel=1e-12)
    # a uniform solid slab: the second-moment height is its height
    rng = np.random.default_rng(0)
    z = rng.uniform(0, 10e-6, 200000)
    x = np.column_stack([rng.uniform(-5e-6, 5e-6, len(z)), rng.uniform(0, 4e-6, len(z)), z])
    g = bd.beam_geometry(x, np.full(len(z), 1e-12), 0.0, L)
    assert g["beam_height_second_moment"] == pytest.approx(10e-6, rel=0.01)
    # a rough top (every other column one layer higher): the envelope is the highest
    rough = beam(nz=6)
    x = rough.position
    drop = (x[:, 2] > 10e-6) & (np.floor((x[:, 0] + 25e-6) / 2e-6) % 2 == 0)
    g = bd.beam_geometry(x[~drop], rough.radius[~drop], 0.0, L)
    assert g["beam_height"] == pytest.approx(12e-6, rel=1e-12)
    assert 10e-6 < g["beam_height_second_moment"] < 12e-6


def test_span_from_contacts_on_supports():
    r, Rs = 1e-6, 5e-6
    # two spheres resting on the tops of the supports, and one touching the left one off its top
    sup = [(-17e-6, -Rs, Rs), (17e-6, -Rs, Rs)]
    x = np.array([[-17e-6, 0.0, r - 1e-12], [17e-6, 0.0, r - 1e-12]])
    assert bd.support_span(x, np.full(2, r), sup) == pytest.approx(34e-6, rel=1e-12)
    ang = 0.2
    off = [-17e-6 + (Rs + r) * math.sin(ang), 0.0, -Rs + (Rs + r) * math.cos(ang) - 1e-12]
    x3 = np.vstack([x, off])
    expect = 17e-6 - 0.5 * (-17e-6 + (-17e-6 + Rs * math.sin(ang)))
    assert bd.support_span(x3, np.full(3, r), sup) == pytest.approx(expect, rel=1e-9)


def test_opened_contacts_side_and_position():
    t = beam()
    x0 = t.position.copy()
    x0[:, 0] *= 1 - 1e-9  # all lattice neighbours overlap slightly
    x0[:, 1] *= 1 - 1e-9
    x0[:, 2] *= 1 - 1e-9
    mid = np.abs(x0[:, 0]) < 0.5e-6
    x1 = x0.copy()
    x1[mid & (x0[:, 2] < 2e-6)] -= [0, 0, 5e-8]  # the bottom spheres at mid-span come away
    x2 = x1.copy()
    x2[mid & (x0[:, 2] > 8e-6)] += [0, 0, 5e-8]  # later the top ones
    op = bd.opened_contacts(x0, [(1e-3, x0), (2e-3, x1), (3e-3, x2)], t.radius, 5e-6)
    assert op["reference_contacts"] == 24 * 5 * 5 + 2 * 25 * 4 * 5
    first = op["time"] == 2e-3
    assert first.sum() == 15 and set(op["side"][first]) == {"tensile"}  # each: the sphere above, two along x
    assert abs(op["position"][first, 0].mean()) < 1e-12
    later = op["time"] == 3e-3
    assert later.sum() == 15 and set(op["side"][later]) == {"compressive"}
    fs = bd.failure_start(op, 0.0)
    assert fs["failure_side"] == "tensile" and abs(fs["failure_x"]) < 1e-12 and fs["first_opened"] == 15
    assert fs["failure_time"] == 2e-3


def test_analyse_bending_cli(tmp_path):
    import json
    import subprocess
    import sys

    S = euler_stiffness()
    d_up = np.linspace(0, 2e-7, 400)
    F_up = S * d_up
    F_up[d_up >= 1.5e-7] -= 0.25 * S * 1.5e-7  # one drop at 0.15 um
    d_dn = np.linspace(2e-7, 0, 200)
    F_dn = np.clip(F_up[-1] * (d_dn - 1.2e-7) / 0.8e-7, 0, None)  # back to zero force at 0.12 um
    d, F = np.r_[d_up, d_dn], np.r_[F_up, F_dn]
    rows = "\n".join(f"{k} {float(a) * 1e6!r} {float(b) * 1e3!r}" for k, (a, b) in enumerate(zip(d, F)))
    (tmp_path / "print.txt").write_text("# step deflection[um] force[mN]\n" + rows + "\n")
    args = ["--span", str(L), "--width", str(W), "--height", str(H), "--deflection-column", "1",
            "--force-column", "2", "--deflection-scale", "1e-6", "--force-scale", "1e-3"]
    p = subprocess.run([sys.executable, "-m", "demwf.cli", "analyse", "bending", str(tmp_path / "print.txt"), *args,
                        "--json"], capture_output=True, text=True)
    assert p.returncode == 0, p.stderr
    s = json.loads(p.stdout)
    assert s["flexural_modulus"] == pytest.approx(E, rel=0.01)
    assert s["n_load_drops"] == 1 and s["first_drop_deflection"] == pytest.approx(1.5e-7, rel=0.01)
    assert s["flexural_yield"] == pytest.approx(3 * L * S * 1.5e-7 / (2 * W * H * H), rel=0.01)
    assert s["residual_deflection"] == pytest.approx(1.2e-7 + 0.01 * 0.8e-7 * (F_up.max() / F_up[-1]), rel=0.01)
    assert (tmp_path / "print-bending" / "force_deflection.png").exists()
    p = subprocess.run([sys.executable, "-m", "demwf.cli", "analyse", "bending", str(tmp_path / "print.txt"),
                        *args[:4]], capture_output=True, text=True)
    assert p.returncode == 2 and p.stderr.strip() == "demwf: error: --height = None: allowed range (0, inf) m (the beam's height)"


@pytest.mark.parametrize("noise", [0.0, 0.01])
def test_toe_compensation(noise):
    """A toe (a soft start while the beam seats), the elastic part, yield: the elastic slope, the limit and the
    corrected zero are recovered within 1 % (of the toe length for the zero)."""
    from demwf.analysis.curves import toe_segmented_fit

    rng = np.random.default_rng(5)
    S = euler_stiffness()
    d = np.linspace(0, 4e-7, 500)
    toe_end, dy = 1.5e-7, 2.8e-7
    F = np.where(d < toe_end, 0.05 * S * d, 0.05 * S * toe_end + S * (d - toe_end))
    F = np.where(d > dy, F[np.searchsorted(d, dy)] + 0.2 * S * (d - dy), F)
    F = F + noise * F.max() * rng.standard_normal(len(d))
    o = toe_segmented_fit(d, F)
    assert o["toe"]
    assert o["slope"] == pytest.approx(S, rel=0.01)
    assert o["breakpoint"] == pytest.approx(dy, rel=0.01)
    assert o["toe_end"] == pytest.approx(toe_end, rel=0.02)
    assert abs(o["zero_offset"] - (toe_end - 0.05 * toe_end)) < 0.01 * toe_end
    # without a toe: no toe reported, the same elastic slope
    F2 = np.where(d < dy, S * d, S * dy + 0.2 * S * (d - dy))
    o2 = toe_segmented_fit(d, F2)
    assert not o2["toe"] and o2["slope"] == pytest.approx(S, rel=0.01) and abs(o2["zero_offset"]) < 1e-9


def test_a_straight_curve_has_no_elastic_limit():
    """Within the record the beam stays elastic: no breakpoint is invented (the F test and the 10 % slope change
    say so), the stiffness is that of the whole line, and a small seating toe does not change that."""
    rng = np.random.default_rng(11)
    S = euler_stiffness()
    d = np.linspace(0, 1e-7, 600)
    F = S * d + 0.005 * S * 1e-7 * rng.standard_normal(len(d))
    loading = np.ones(len(d), bool)
    out = bd.curve(d, F, L, W, H, loading, ~loading)
    assert not out["elastic_limit_reached"] and math.isnan(out["elastic_limit_deflection"])
    assert out["flexural_modulus"] == pytest.approx(E, rel=0.01)
    assert not out["toe"] and out["n_load_drops"] == 0


def test_contacts_across_a_periodic_width():
    """A strip periodic along y: spheres touching across the boundary are in contact, and a sphere that wraps
    around the boundary between frames opens no contact."""
    r = np.full(3, 1e-6)
    x = np.array([[0.0, 0.1e-6, 0.0], [0.0, 9.95e-6, 0.0], [0.0, 5e-6, 0.0]])  # 0 and 1 touch across y = 0
    assert bd.contacts(x, r).tolist() == []
    assert bd.contacts(x, r, period_y=10e-6).tolist() == [[0, 1]]
    later = x.copy()
    later[0, 1] = 9.99e-6  # sphere 0 wrapped to the top: still 0.04 um from sphere 1
    op = bd.opened_contacts(x, [(1.0, later)], r, 0.0, period_y=10e-6)
    assert op["reference_contacts"] == 1 and len(op["time"]) == 0
    later[0, 1] = 7.5e-6  # now 2.45 um apart: open, midpoint taken on the minimum image
    op = bd.opened_contacts(x, [(1.0, later)], r, 0.0, period_y=10e-6)
    assert len(op["time"]) == 1 and op["position"][0, 1] == pytest.approx(8.725e-6)


def test_chord_modulus_of_a_straight_and_of_a_yielding_curve():
    """ISO 178's chord modulus between 0.05 % and 0.25 % outer-fibre strain recovers a straight curve's modulus
    exactly and ignores what happens beyond 0.25 % (here a yield at 0.3 %)."""
    l, w, h, E = 34e-6, 10e-6, 10e-6, 3e9
    S = 4 * E * w * h**3 / l**3
    d = np.linspace(0.0, 0.006 * l * l / (6 * h), 400)
    F = S * np.minimum(d, 0.003 * l * l / (6 * h))
    assert bd.chord_modulus(d, F, l, w, h) == pytest.approx(E, rel=1e-12)
    assert bd.chord_modulus(d[:3], F[:3], l, w, h) != bd.chord_modulus(d[:3], F[:3], l, w, h)  # NaN: too few
    # a beam that gives way inside the window (the force falls by 70 % and the deflection runs on, as the E4 full
    # beam of seed 1 did on 2026-12-23): no negative modulus, NaN
    at = 0.0008 * l * l / (6 * h)
    broke = np.where(d < at, F, 0.3 * S * at)
    assert np.isnan(bd.chord_modulus(d, broke, l, w, h))


def test_nonaffine_rearrangement_found_where_planted():
    """Falk & Langer's D2_min: zero under any affine map, a planted slip of one sphere on the top side found
    there, first, and nothing found under elastic noise."""
    rng = np.random.default_rng(3)
    t = beam()
    r = t.radius
    x0 = t.position + rng.normal(0.0, 0.02 * r.mean(), t.position.shape)  # a disordered reference
    F = np.array([[1.002, 0.0, 0.003], [0.0, 0.999, 0.0], [-0.001, 0.0, 1.001]])  # bending-like shear + stretch
    x1 = x0 @ F.T
    D = bd.nonaffine_displacement(x0, x1, r)
    assert np.nanmax(D) < 1e-9 * r.mean()
    noisy = x1 + rng.normal(0.0, 1e-3 * r.mean(), x1.shape)
    assert np.nanmax(bd.nonaffine_displacement(x0, noisy, r)) < 0.05 * r.mean()
    top = np.argmin(np.abs(x0[:, 0] - 3e-6) + np.abs(x0[:, 2] - x0[:, 2].max()) + np.abs(x0[:, 1] - 2e-6))
    x2 = noisy.copy()
    x2[top] += [0.3 * r[top], 0.0, 0.0]  # one sphere slips past its neighbours
    z_mid = 0.5 * (x0[:, 2].min() + x0[:, 2].max())
    out = bd.rearrangements(x0, [(1.0, noisy), (2.0, x2)], r, z_mid)
    assert len(out["time"]) >= 1 and set(out["time"]) == {2.0}
    assert out["particles"][np.argmax(bd.nonaffine_displacement(x0, x2, r)[out["particles"]])] == top
    fs = bd.failure_start(out, 0.0)
    assert fs["failure_side"] == "compressive"
    assert abs(fs["failure_x"] - 3e-6) < 2 * r.mean()


def test_rattlers_are_not_held_and_not_counted_as_rearranged():
    """demwf.specimens.beams.held: a sphere with 4 contacts carries load, its 1-contact neighbours do not; and
    ``rearrangements(among=...)`` leaves out spheres the mask excludes (the planted slip of the test above,
    reported without the mask, is not reported when that sphere is masked out)."""
    from demwf.specimens.beams import held

    r = np.full(6, 1e-6)
    x = np.array([[0, 0, 0], [1.9, 0, 0], [-1.9, 0, 0], [0, 1.9, 0], [0, -1.9, 0], [6, 0, 0]], float) * 1e-6
    assert held(x, r).tolist() == [True, False, False, False, False, False]
    rng = np.random.default_rng(3)
    t = beam()
    x0 = t.position + rng.normal(0.0, 0.02 * t.radius.mean(), t.position.shape)
    top = int(np.argmax(x0[:, 2]))
    x2 = x0.copy()
    x2[top] += [0.3 * t.radius[top], 0.0, 0.0]
    z_mid = 0.5 * (x0[:, 2].min() + x0[:, 2].max())
    assert top in bd.rearrangements(x0, [(1.0, x2)], t.radius, z_mid)["particles"]
    keep = np.ones(len(x0), bool)
    keep[top] = False
    assert top not in bd.rearrangements(x0, [(1.0, x2)], t.radius, z_mid, among=keep)["particles"]


def planted_mechanism(yielding, steps=(10,), noise=0.0, seed=0):
    """A loading record whose travel splits elastically into the span's deflection, the supports' sink and the
    local indentation (compliances 50, 20, 30 % of the total) except for the ``yielding`` part, which takes up
    what the others do not during drops of 30 % spread over ``steps`` samples each (at 100, 200, ... nm)."""
    n = 400
    d = np.linspace(0.0, 4e-7, n)
    k = 1.0  # N/m
    F = k * d
    for i, w in enumerate(steps):
        i0 = 100 * (i + 1)
        drop = np.clip((np.arange(n) - i0) / w, 0.0, 1.0)
        F = F - 0.3 * F[i0] * drop
    F = F + noise * np.random.default_rng(seed).standard_normal(n) * F.max()
    c = dict(zip(bd.MECHANISMS, (0.5 / k, 0.2 / k, 0.3 / k)))
    parts = {m: c[m] * F for m in bd.MECHANISMS}
    parts[yielding] = d - sum(parts[m] for m in bd.MECHANISMS if m != yielding)
    return d, F, parts


@pytest.mark.parametrize("yielding", bd.MECHANISMS)
def test_drop_mechanism_names_the_part_that_yields(yielding):
    """A planted drop is named by the part that yields while the others give back what they held; the
    increments are read across the drop and add up to the travel."""
    d, F, parts = planted_mechanism(yielding, steps=(6, 6, 6), noise=0.001)
    found = bd.drop_mechanisms(d, parts["bending"], parts["supports"], F)
    assert [x["mechanism"] for x in found] == [yielding] * 3
    for x, at in zip(found, (1e-7, 2e-7, 3e-7)):
        assert x["deflection"] == pytest.approx(at, abs=5e-9)  # where it has fallen half-way: 3 samples in
        a, b = x["index"], x["index_after"]
        for m in bd.MECHANISMS:
            assert x[m] == pytest.approx(parts[m][b] - parts[m][a], rel=1e-12, abs=1e-24)
        assert x["bending"] + x["supports"] + x["indenter"] == pytest.approx(x["travel"], rel=1e-12)
        assert x[yielding] > x["travel"]  # it took the travel and what the elastic parts gave back


def test_a_drop_faster_than_the_sampling_is_unresolved():
    d, F, parts = planted_mechanism("indenter", steps=(1,))
    (x,) = bd.drop_mechanisms(d, parts["bending"], parts["supports"], F)
    assert x["mechanism"] == "unresolved" and x["index_after"] - x["index"] < 3
    # and a drop with no part above the share is unresolved too
    (y,) = bd.drop_mechanisms(d, parts["bending"], parts["supports"], F, share=2.0)
    assert y["mechanism"] == "unresolved"


def test_chord_window_reached_before_the_first_drop_or_not():
    """A beam that gives way inside the chord window (a 30 % drop at 0.15 % strain, then a plateau): the
    summary says the window was not complete (the chord then fits the plateau too, as ISO 178's chord does);
    a straight curve completes it."""
    l, w, h, E = L, W, H, 3e9
    S = 4 * E * w * h**3 / l**3
    d = np.linspace(0.0, 0.006 * l * l / (6 * h), 600)
    at = 0.0015 * l * l / (6 * h)
    F = np.where(d < at, S * d, 0.7 * S * at)
    loading = np.ones(len(d), bool)
    out = bd.curve(d, F, l, w, h, loading, ~loading)
    assert out["n_load_drops"] == 1 and out["first_drop_deflection_contact"] == pytest.approx(at, rel=0.01)
    assert not out["chord_window_complete"]
    assert out["flexural_modulus_chord"] == bd.chord_modulus(d, F, l, w, h) < 0.8 * E
    straight = bd.curve(d, S * d, l, w, h, loading, ~loading)
    assert straight["chord_window_complete"] and straight["flexural_modulus_chord"] == pytest.approx(E, rel=1e-9)


def test_conventional_stress_and_strength_of_a_beam_that_does_not_break():
    """ISO 178's stress at the conventional deflection (3.5 % outer-fibre strain, carried over from its
    1.5 h on a 16 h span) on a bilinear curve with known slopes, and the flexural strength at the peak:
    inside the test when the force falls before the end, flagged when it still rises there."""
    l, w, h = L, W, H
    S = euler_stiffness()
    sC = bd.CONVENTIONAL_STRAIN * l * l / (6 * h)
    assert bd.CONVENTIONAL_STRAIN == pytest.approx(6 * 1.5 * h / (16 * h) ** 2 * h)
    d = np.linspace(0.0, 1.5 * sC, 3001)
    dy = 0.3 * sC
    F = loading_curve(d, S, dy, 0.2 * S)
    loading = np.ones(len(d), bool)
    out = bd.curve(d, F, l, w, h, loading, ~loading)
    expect = 3 * l * (S * dy + 0.2 * S * (sC - dy)) / (2 * w * h * h)
    assert out["flexural_stress_conventional"] == pytest.approx(expect, rel=1e-9)
    assert out["conventional_deflection"] == pytest.approx(sC, rel=1e-12)
    assert out["flexural_strength"] == pytest.approx(3 * l * F[-1] / (2 * w * h * h), rel=1e-12)
    assert not out["strength_in_test"]
    # the loading stops short of the conventional deflection: no value
    short = d < 0.9 * sC
    assert math.isnan(bd.conventional_stress(d[short], F[short], l, w, h))
    # a curve that peaks inside the test and falls: the strength is the peak's stress
    G = np.where(d < sC, F, F[np.searchsorted(d, sC)] - 0.5 * S * (d - sC))
    peak = bd.curve(d, G, l, w, h, loading, ~loading)
    assert peak["strength_in_test"]
    assert peak["flexural_strength"] == pytest.approx(bd.flexural_stress(G.max(), l, w, h), rel=1e-12)


def test_rupture_ends_the_record_only_when_the_force_never_comes_back():
    """A linear rise to a peak and a fall to debris-level force is a rupture at the first sample below 10 % of
    the peak; a partial drop, or a fall that the beam recovers from (above half the peak), is none."""
    rise = np.linspace(0.0, 1.0, 50)
    loading = np.ones(80, bool)
    brittle = np.concatenate([rise, [0.5, 0.05], np.full(28, 0.02)])
    assert bd.rupture(brittle, loading) == 51
    partial = np.concatenate([rise, np.full(30, 0.3)])
    assert bd.rupture(partial, loading) is None
    recovers = np.concatenate([rise, [0.05], np.linspace(0.1, 0.8, 29)])
    assert bd.rupture(recovers, loading) is None
    unloading_only = loading.copy()
    unloading_only[50:] = False  # samples after the loading do not count
    assert bd.rupture(brittle, unloading_only) is None
