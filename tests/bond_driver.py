"""Drive one bond's kernel (engine.bonds) through a prescribed rigid rotation of the pair, step by step.

Used by the tests and docs/reports/bonds.md: the pair (bond along z, length L0) turns about ``axis`` at ``steps_per_turn``
steps per turn; positions follow the exact rotation, the velocities are the chords over the step (what the
velocity-Verlet drift presents), the spins the constant angular velocity, orientations by
:func:`engine.bonds.rotate_quaternions`.  Returns the bond's force and moment on j in the pair's body frame
at the end against the start.
"""

import math

import numpy as np

from demwf.engines.reference.bonds import kernel_arrays, qconj
from demwf.scene import bonds as bondlib
from demwf_engine import bonds as BD


def rotation(axis, angle):
    a = np.asarray(axis, float) / np.linalg.norm(axis)
    K = np.array([[0, -a[2], a[1]], [a[2], 0, -a[0]], [-a[1], a[0], 0]])
    return np.eye(3) + math.sin(angle) * K + (1 - math.cos(angle)) * K @ K


def rigid_rotation(law, axis, steps_per_turn, turns, preload=True, r=1e-4, L0=2.1e-4, w=1e3):
    model = bondlib.BondModel(law=law, normal_stiffness_per_area=1e14, shear_stiffness_per_area=1e14, radius=5e-5)
    table = bondlib.BondTable([1], [2], [L0])
    x0 = np.array([[0.0, 0.0, 0.0], [0.0, 0.0, L0]])
    Bd = kernel_arrays(model, table, np.array([1, 2]), x0)
    if preload:  # a loaded bond: shear along x, tension, a bending and a twisting moment (in the start frame)
        if law == "parallel":
            Bd[3][:8, 0] = (1e-4, 2e-4, 0.0, 0.0, 3e-9, 0.0, 5e-9, 0.0)
        else:  # the same loads as a deformation against the bonding state (n0_j tilted, reference twisted)
            kn, kt = model.stiffnesses()["axial"], model.stiffnesses()["shear"]
            kb, ktw = model.stiffnesses()["bending"], model.stiffnesses()["twisting"]
            table = bondlib.BondTable([1], [2], [L0 - 1e-4 / kn])
            Bd = kernel_arrays(model, table, np.array([1, 2]), x0)
            lj = 0.5 * table.length[0]
            t = 2e-4 / kt / lj  # tilt of j's reference direction that gives a shear displacement along x
            Bd[3][3:6, 0] = (-math.sin(t), 0.0, math.cos(t))
            # reference relative orientation: j turned by -(bend about y, twist about z) so the deviation is +
            th = np.array([0.0, 5e-9 / kb, 3e-9 / ktw])
            ang = np.linalg.norm(th)
            q = np.concatenate([[math.cos(ang / 2)], math.sin(ang / 2) * th / ang])
            Bd[3][6:10, 0] = qconj(q)
    dt = 2 * math.pi / w / steps_per_turn
    dth = w * dt
    P = np.zeros((2, 10, 3))
    P[:, 8, 0] = 1.0
    I = np.zeros((6, 2))
    I[0], I[1], I[5] = r, 1.0, (1, 2)
    first = np.zeros(3, np.int64)
    nbr = np.zeros(0, np.int64)
    pk = np.zeros((0, 3))
    BD.update_rows(I, Bd, first, nbr, pk)
    Lp, hL = np.zeros(3), np.full(3, np.inf)
    om = w * np.asarray(axis, float) / np.linalg.norm(axis)
    c0 = 0.5 * (x0[0] + x0[1])

    def loads():
        return Bd[4][0, 0:3].copy(), Bd[4][0, 3:6].copy()

    P[:, 0] = x0
    P[:, 2] = om
    BD.forces(P, I, Bd, Lp, hL, dt, False, 0, first, nbr, pk, 1)
    F0, M0 = loads()
    n = int(round(turns * steps_per_turn))
    for k in range(1, n + 1):
        R1, R0 = rotation(axis, k * dth), rotation(axis, (k - 1) * dth)
        P[:, 0] = c0 + (x0 - c0) @ R1.T
        P[:, 1] = ((x0 - c0) @ R1.T - (x0 - c0) @ R0.T) / dt
        BD.rotate_quaternions(P, dt, 1)
        P[:, 3:5] = 0.0
        BD.forces(P, I, Bd, Lp, hL, dt, True, k, first, nbr, pk, 1)
    F1, M1 = loads()
    R = rotation(axis, n * dth)
    out = {"F0": F0, "M0": M0, "F_body": R.T @ F1, "M_body": R.T @ M1, "unloaded_force": math.nan,
           "force_departure": math.nan, "moment_departure": math.nan}
    if preload:
        out["force_departure"] = float(np.linalg.norm(R.T @ F1 - F0) / np.linalg.norm(F0))
        out["moment_departure"] = float(np.linalg.norm(R.T @ M1 - M0) / np.linalg.norm(M0))
    else:
        out["unloaded_force"] = float(np.linalg.norm(F1))
    return out
