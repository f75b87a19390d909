"""Indentation analyses recover known inputs from synthetic curves (clean and noisy) within 1 %."""

import math

import numpy as np
import pytest

from demwf.analysis import indentation as ind

R = 2e-3


def hinge(h, S=2.0e4, hy=1e-4, S2=5e3):
    return np.where(h < hy, S * h, S * hy + S2 * (h - hy))


@pytest.mark.parametrize("noise", [0.0, 0.01])
def test_elastic_limit_recovers_slope_and_breakpoint(noise):
    rng = np.random.default_rng(1)
    h = np.linspace(0, 4e-4, 400)
    F = hinge(h)
    F = F + noise * F.max() * rng.standard_normal(len(h))
    out = ind.elastic_limit(h, F)
    assert out["indentation_stiffness"] == pytest.approx(2.0e4, rel=0.01)
    assert out["elastic_limit_depth"] == pytest.approx(1e-4, rel=0.01)
    assert out["elastic_limit_depth_low"] <= 1e-4 * (1 + 1e-9) and out["elastic_limit_depth_high"] >= 1e-4 * (1 - 1e-9)
    assert out["post_yield_stiffness"] == pytest.approx(5e3, rel=0.02)
    assert out["elastic_limit_force"] == pytest.approx(2.0, rel=0.01)


def test_elastic_limit_interval_widens_with_noise():
    rng = np.random.default_rng(2)
    h = np.linspace(0, 4e-4, 400)
    widths = []
    for noise in (0.002, 0.02):
        F = hinge(h) + noise * 4.0 * rng.standard_normal(len(h))
        o = ind.elastic_limit(h, F)
        widths.append(o["elastic_limit_depth_high"] - o["elastic_limit_depth_low"])
    assert widths[1] > widths[0] > 0


@pytest.mark.parametrize("m", [1.2, 1.5, 2.0])
def test_oliver_pharr_recovers_power_law(m):
    hmax, hf, Pmax = 3e-4, 2.4e-4, 1.5
    alpha = Pmax / (hmax - hf) ** m
    h = np.linspace(hmax, hf + 0.2 * (hmax - hf), 200)
    F = alpha * (h - hf) ** m
    out = ind.oliver_pharr(h, F, R, upper=0.5)
    assert out["resolved"]
    assert out["unloading_exponent"] == pytest.approx(m, rel=1e-3)
    Su = m * alpha * (hmax - hf) ** (m - 1)
    assert out["unloading_stiffness"] == pytest.approx(Su, rel=0.01)
    assert out["final_depth"] == pytest.approx(hf, rel=0.01)
    hc = hmax - 0.75 * Pmax / Su
    A = math.pi * (2 * R * hc - hc * hc)
    assert out["contact_depth"] == pytest.approx(hc, rel=0.01)
    assert out["hardness"] == pytest.approx(Pmax / A, rel=0.01)
    assert out["indentation_modulus_unloading"] == pytest.approx(math.sqrt(math.pi) / (2 * math.sqrt(A)) * Su,
                                                                 rel=0.01)


def test_oliver_pharr_noisy():
    rng = np.random.default_rng(3)
    hmax, hf, Pmax, m = 3e-4, 2.4e-4, 1.5, 1.5
    h = np.linspace(hmax, hf, 300)
    F = Pmax * ((h - hf) / (hmax - hf)) ** m
    F = F + 0.005 * Pmax * rng.standard_normal(len(F))
    F[0] = Pmax
    out = ind.oliver_pharr(h, F, R)
    assert out["unloading_stiffness"] == pytest.approx(m * Pmax / (hmax - hf), rel=0.03)


def test_unresolved_unloading_says_so():
    h = np.array([3e-4, 2.999e-4, 2.998e-4])
    F = np.array([1.5, 0.2, 0.0])  # the source's sudden reversal: the force collapses within a step or two
    out = ind.oliver_pharr(h, F, R)
    assert not out["resolved"] and math.isnan(out["unloading_stiffness"])
    assert "too fast" in out["unloading_reason"]


def test_area_function_and_markers():
    h = 1e-4
    assert ind.projected_area(h, R) == pytest.approx(math.pi * (2 * R * h - h * h))
    S = 2e4
    assert ind.indentation_modulus(S, h, R) == pytest.approx(math.sqrt(math.pi) / (2 * math.sqrt(
        math.pi * (2 * R * h - h * h))) * S)
    hmf = ind.mesarovic_fleck_depth(R)
    assert math.sqrt(2 * R * hmf - hmf * hmf) == pytest.approx(0.16 * R, rel=1e-12)


def test_contact_half_width_and_line_contact():
    # spheres of radius r touching a cylinder of radius R (axis along y at x0, z0) at angles within +-phi
    r, x0, z0, phi = 1e-4, 5e-3, 8e-3, 0.2
    th = np.linspace(-phi, phi, 21) - math.pi / 2
    pos = np.column_stack([x0 + (R + r - 1e-9) * np.cos(th), np.zeros_like(th), z0 + (R + r - 1e-9) * np.sin(th)])
    far = np.array([[x0 + 3 * R, 0.0, z0]])
    a = ind.contact_half_width(np.vstack([pos, far]), np.full(22, r), x0, z0, R)
    assert a == pytest.approx(R * math.sin(phi), rel=1e-9)
    # plane-strain Hertz: a^2 = 4 P' R / (pi E*)
    Es, w = 1.25e8, 1e-3
    P = math.pi * Es * a * a / (4 * R) * w
    lc = ind.line_contact(P, a, w, R)
    assert float(lc["line_contact_modulus"]) == pytest.approx(Es, rel=1e-12)
    assert float(lc["line_hardness"]) == pytest.approx(P / (2 * a * w))


def test_elastic_limit_with_measured_noise():
    """The hinge curve plus the noise of a measured loading curve (tests/data, 2.4 % of the peak rms)."""
    from pathlib import Path

    noise = np.load(Path(__file__).parent / "data" / "indentation_noise.npz")["residual"]
    h = np.linspace(0, 4e-4, len(noise))
    clean = hinge(h)
    est = []
    for shift in range(0, len(noise), 29):  # the same noise, shifted along the curve: 11 realisations
        F = clean + np.roll(noise, shift) * clean.max()
        est.append(ind.elastic_limit(h, F))
    S = np.array([e["indentation_stiffness"] for e in est])
    hy = np.array([e["elastic_limit_depth"] for e in est])
    assert abs(np.mean(S) / 2e4 - 1) < 0.01
    assert abs(np.mean(hy) / 1e-4 - 1) < 0.01
    inside = [e["elastic_limit_depth_low"] <= 1e-4 <= e["elastic_limit_depth_high"] for e in est]
    assert np.mean(inside) >= 0.8  # a 95 % interval: correlated noise makes it a little optimistic


def test_not_a_power_law_is_not_resolved():
    """A measured-like unloading with creep (flat, then steep, then flat) is refused, with the reason."""
    h = np.linspace(2.75e-4, 2.74e-4, 500)
    x = (h[0] - h) / 1e-6
    F = 1.31e-4 - 8e-5 / (1 + np.exp(-(x - 0.15) / 0.05))  # a sigmoid drop, no power law
    out = ind.oliver_pharr(h, F, R)
    assert not out["resolved"] and "not a power law" in out["unloading_reason"]


@pytest.mark.parametrize("noise", [0.0, 0.01])
def test_properties_at_the_limit_carry_its_interval(noise):
    """One sharp limit: every window finds it, and the stiffness, modulus and Tabor yield intervals hold the
    values at the true limit and stay narrow."""
    rng = np.random.default_rng(3)
    h = np.linspace(0, 4e-4, 400)
    F = hinge(h) + noise * 2.0 * rng.standard_normal(len(h))
    o = ind.elastic_limit(h, F, R=R)
    assert o["elastic_limit_stable"]
    true = {"indentation_stiffness": 2.0e4, "indentation_modulus": ind.indentation_modulus(2.0e4, 1e-4, R),
            "tabor_yield": 2.0 / float(ind.projected_area(1e-4, R)) / ind.TABOR}
    for k, v in true.items():
        assert o[f"{k}_low"] <= o[k] <= o[f"{k}_high"]
        # the interval is the limit's share only (the slope's own scatter is in its stderr): within 1 % here
        assert o[f"{k}_low"] <= v * 1.01 and o[f"{k}_high"] >= v * 0.99, k
        assert o[f"{k}_high"] - o[f"{k}_low"] < 0.05 * v, k


def test_an_ambiguous_limit_widens_the_modulus_interval():
    """Two kinks of near-equal weight: the fits of 80 % of the record choose the first, the whole record the
    second; the modulus interval holds both moduli and the limit is flagged unstable."""
    h = np.linspace(0, 3e-4, 300)
    F = 3e4 * h - 1.2e4 * np.maximum(h - 0.6e-4, 0) - 1.4e4 * np.maximum(h - 2.2e-4, 0)
    whole, part = ind.elastic_limit(h, F, R=R), ind.elastic_limit(h, F, R=R, fit_to=0.8)
    assert whole["elastic_limit_depth"] > 1.8e-4 and part["elastic_limit_depth"] < 0.8e-4
    assert not whole["elastic_limit_stable"]
    for E in (whole["indentation_modulus"], part["indentation_modulus"]):
        assert whole["indentation_modulus_low"] <= E * (1 + 1e-9)
        assert whole["indentation_modulus_high"] >= E * (1 - 1e-9)
    assert whole["indentation_modulus_high"] > 1.5 * whole["indentation_modulus_low"]


def test_initial_stiffness_is_the_slope_over_a_fixed_window():
    """``initial_stiffness`` is the slope over the first INITIAL_WINDOW of depth, wherever the limit falls: on a
    hinge at 150 um it is the first slope, on one at 60 um the least-squares slope of both segments' part."""
    h = np.linspace(0, 4e-4, 801)
    s = ind.curve(h, hinge(h, hy=1.5e-4), R, np.ones(len(h), bool), np.zeros(len(h), bool))
    assert s["initial_stiffness"] == pytest.approx(2.0e4, rel=1e-9)
    g = hinge(h, hy=6e-5)
    m = h <= ind.INITIAL_WINDOW
    expect = np.polyfit(h[m], g[m], 1)[0]
    assert ind.window_slope(h, g, 0.0, ind.INITIAL_WINDOW) == pytest.approx(expect, rel=1e-12)
    assert 5e3 < expect < 2.0e4 * 0.95  # the second segment lowers it: a planted error would show
    assert math.isnan(ind.window_slope(h[h < 8e-5], g[h < 8e-5], 0.0, ind.INITIAL_WINDOW))  # record too short
