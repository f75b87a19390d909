"""Analytic contact mechanics: closed forms, derivatives and limits."""

import math

import numpy as np
import pytest

from demwf.physics import analytic

R, G, NU, RHO = 1e-6, 2.83e11, 0.28, 4240.0
E = analytic.youngs_from_shear(G, NU)


def test_rayleigh_step_matches_source_ratio():
    # the source's E5 step 1.25e-10 s is "about 30 % of T_R" (experiments.md)
    tr = analytic.rayleigh_timestep(R, RHO, G, NU)
    assert 0.29 < 1.25e-10 / tr < 0.31


def test_effective_moduli_identical_spheres():
    assert analytic.effective_youngs(E, NU, E, NU) == pytest.approx(E / (2 * (1 - NU**2)), rel=1e-14)
    # G* = G / (2 (2 - nu)) for identical materials
    assert analytic.effective_shear(E, NU, E, NU) == pytest.approx(G / (2 * (2 - NU)), rel=1e-14)
    assert analytic.effective_radius(R, R) == R / 2
    assert analytic.effective_radius(R) == R


def test_hertz_equals_source_form():
    # source: F = E/(3(1-nu^2)) sqrt(2 r) d^1.5 for identical spheres
    d = np.geomspace(1e-12, 1e-8, 7)
    Es, Rs = analytic.effective_youngs(E, NU, E, NU), R / 2
    src = E / (3 * (1 - NU**2)) * math.sqrt(2 * R) * d**1.5
    np.testing.assert_allclose(analytic.hertz_force(d, Es, Rs), src, rtol=1e-13)


@pytest.mark.parametrize("variant", analytic.AREA_VARIANTS)
@pytest.mark.parametrize("r2", [R, 2.5 * R])
def test_area_slope_is_derivative(variant, r2):
    d = np.geomspace(1e-11, 1e-8, 9)
    h = d * 1e-6
    num = (analytic.cohesion_area(d + h, R, r2, variant) - analytic.cohesion_area(d - h, R, r2, variant)) / (2 * h)
    np.testing.assert_allclose(analytic.cohesion_area_slope(d, R, r2, variant), num, rtol=1e-6)


def test_area_variants_equal_spheres():
    d = np.array([1e-10, 1e-9, 3e-8])
    np.testing.assert_allclose(analytic.cohesion_area(d, R, R, "sjkr"), math.pi * (R * d - d**2 / 4), rtol=1e-9)
    np.testing.assert_allclose(analytic.cohesion_area(d, R, R, "doubled"), math.pi * (2 * R * d - d**2), rtol=1e-9)
    np.testing.assert_allclose(analytic.cohesion_area(d, R, R, "sjkr2"), 2 * math.pi * R * d, rtol=1e-14)
    assert analytic.cohesion_area(-1e-9, R, R, "sjkr2") == 0


@pytest.mark.parametrize("variant", analytic.AREA_VARIANTS)
@pytest.mark.parametrize("gamma", [1e9, 5e9, 1e10])
def test_characteristic_points(variant, gamma):
    law = analytic.PairLaw(R, R, E, NU, E, NU, gamma, variant)
    deq = law.equilibrium_overlap()
    dpo, fpo = law.pull_off()
    assert 0 < dpo < deq
    assert abs(float(law.force(deq))) < 1e-9 * fpo
    assert abs(float(law.slope(dpo))) < 1e-6 * law.tangent_stiffness()
    # pull-off is the most attractive point of the law
    grid = np.linspace(deq * 1e-3, deq, 20001)
    assert fpo == pytest.approx(float(-law.force(grid).min()), rel=1e-6)
    assert law.secant_stiffness() == pytest.approx(fpo / (deq - dpo))


def test_sjkr2_closed_forms_against_bisection():
    law = analytic.PairLaw(R, R, E, NU, E, NU, 5e9, "sjkr2")
    # the generic bisection of the doubled variant tends to sjkr2 at small overlap
    dbl = analytic.PairLaw(R, R, E, NU, E, NU, 5e9, "doubled")
    assert dbl.equilibrium_overlap() == pytest.approx(law.equilibrium_overlap(), rel=1e-2)
    Es, Rs = law.Es, law.Rs
    deq = law.equilibrium_overlap()
    assert float(analytic.hertz_force(deq, Es, Rs)) == pytest.approx(5e9 * 4 * math.pi * Rs * deq, rel=1e-12)


@pytest.mark.parametrize("factor, stable", [(0.99, True), (1.01, False)])
def test_critical_timestep_bounds_velocity_verlet(factor, stable):
    k, m = 3.0e4, 1e-14
    dt = factor * float(analytic.critical_timestep(k, m))
    x, v = 1.0, 0.0
    amp = 0.0
    for _ in range(20000):
        v += -k / m * x * dt / 2
        x += v * dt
        v += -k / m * x * dt / 2
        amp = max(amp, abs(x))
    assert (amp < 1e3) is stable


def test_damping_beta():
    assert analytic.damping_beta(1.0) == 0.0
    e = 0.5
    assert analytic.damping_beta(e) == pytest.approx(math.log(e) / math.sqrt(math.log(e) ** 2 + math.pi**2))
