"""The linearised time-step limit of a packing (demwf.physics.stability) against closed forms."""

import math

import numpy as np
import pytest

from demwf.physics import analytic, stability

E, NU, RHO, R = 2.304e11, 0.28, 4240.0, 1e-6


def _pair(d, restitution=1.0, gamma=0.0):
    x = np.array([[0.0, 0.0, 0.0], [2 * R - d, 0.0, 0.0]])
    return stability.critical_step(x, np.full(2, R), RHO, E, NU, gamma, "sjkr2", restitution, modes=4)


def test_two_spheres_modes_are_the_closed_forms():
    """Two spheres: the normal mode omega^2 = k_n / m* = 2 k_n / m; the stiffest, tangential-rotational mode
    omega^2 = k_t (1/m_1 + 1/m_2 + r_1^2/I_1 + r_2^2/I_2) = 7 k_t / m (I = 2/5 m r^2)."""
    d = 0.1e-6
    m = analytic.sphere_mass(R, RHO)
    Es = analytic.effective_youngs(E, NU, E, NU)
    Gs = analytic.effective_shear(E, NU, E, NU)
    kn, kt = analytic.hertz_stiffness(d, Es, R / 2), analytic.mindlin_stiffness(d, Gs, R / 2)
    s = _pair(d)
    assert s["omega_max"] ** 2 == pytest.approx(max(2 * kn, 7 * kt) / m, rel=1e-10)
    assert s["dt_critical"] == pytest.approx(2 / math.sqrt(7 * kt / m), rel=1e-10)
    # cohesion softens the normal mode only: with gamma large enough the tangential mode stays the stiffest
    assert _pair(d, gamma=1e10)["omega_max"] == pytest.approx(s["omega_max"], rel=1e-10)


def test_damped_limit_of_the_tangential_mode():
    """The contact damping of the tangential-rotational mode: gamma_t = 2 sqrt(5/6) |beta| sqrt(k_t m*) with
    m* = m/2 on a mode of effective mass m/7, zeta = sqrt(5/6) |beta| sqrt(7/2); the limit (2/omega)(sqrt(1 +
    zeta^2) - zeta) is that of velocity Verlet with the damping on the half-step velocity (checked against the
    amplification matrix of that scheme)."""
    e = 0.5
    s = _pair(0.1e-6, restitution=e)
    zeta = math.sqrt(5 / 6) * abs(float(analytic.damping_beta(e))) * math.sqrt(3.5)
    assert s["damping_ratio"] == pytest.approx(zeta, rel=1e-8)
    assert s["dt_damped"] == pytest.approx(s["dt_critical"] * (math.sqrt(1 + zeta**2) - zeta), rel=1e-8)

    def spectral_radius(wdt, z):  # x_{n+1} = x_n + dt v, v_{n+1/2} = v_{n-1/2} + dt (-w^2 x_n - 2 z w v_{n-1/2})
        return max(abs(np.linalg.eigvals(np.array([[1 - wdt**2, wdt * (1 - 2 * z * wdt)],
                                                    [-wdt, 1 - 2 * z * wdt]]))))

    limit = 2 * (math.sqrt(1 + zeta**2) - zeta)
    assert spectral_radius(0.99 * limit, zeta) <= 1 + 1e-12 < spectral_radius(1.01 * limit, zeta)


def test_no_contact_has_no_limit():
    x = np.array([[0.0, 0.0, 0.0], [3 * R, 0.0, 0.0]])
    assert stability.critical_step(x, np.full(2, R), RHO, E, NU)["dt_critical"] == math.inf


def test_rigid_split_of_a_spinning_body():
    """A rigid body translating and spinning has no deformation speed; added noise is what is left over."""
    from demwf.specimens.beams import rigid_split

    rng = np.random.default_rng(1)
    x = rng.normal(size=(200, 3)) * 1e-6
    m = rng.uniform(1.0, 2.0, 200) * 1e-14
    v0, w = np.array([1e-3, -2e-3, 5e-4]), np.array([300.0, -100.0, 50.0])
    c = (m[:, None] * x).sum(0) / m.sum()
    v = v0 + np.cross(w, x - c)
    s = rigid_split(x, v, m)
    assert np.allclose(s["com_velocity"], v0, rtol=1e-12) and np.allclose(s["angular_velocity"], w, rtol=1e-9)
    assert s["deformation_rms_speed"] < 1e-12 * s["rigid_rms_speed"]
    noise = rng.normal(size=v.shape) * 1e-6
    noise -= (m[:, None] * noise).sum(0) / m.sum()  # no net momentum
    assert rigid_split(x, v + noise, m)["deformation_rms_speed"] == pytest.approx(
        float(np.sqrt((noise**2).sum(1).mean())), rel=0.05)
