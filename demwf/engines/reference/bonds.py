"""The bond table as the kernels' arrays (demwf_engine.bonds), and the objective law's state carried across runs."""

from __future__ import annotations

import math

import numpy as np

from demwf.scene.bonds import LAWS, BondModel, BondTable


def kernel_arrays(model: BondModel, table: BondTable, scene_ids, positions):
    """The engine's bond group (engine.bonds): per-bond parameters and the state, fresh bonds initialised.

    ``scene_ids`` and ``positions`` [m] of the particles (any order, one row per id).
    """
    nb = len(table)
    law = LAWS.index(model.law)
    par = np.zeros((nb, 12))
    k = model.stiffnesses()
    par[:, 0], par[:, 1], par[:, 2], par[:, 3] = k["axial"], k["shear"], k["twisting"], k["bending"]
    par[:, 4] = table.length
    if model.law != "harmonic":
        s = model.section()
        par[:, 5], par[:, 6], par[:, 7], par[:, 8], par[:, 9] = model.radius, s["A"], s["B"], s["J"], s["c_twist"]
    par[:, 10] = model.tensile_strength or math.inf
    par[:, 11] = model.shear_strength or math.inf
    state = np.array(table.state, float)
    if model.law == "objective":
        fresh = ~state.any(axis=1)
        if fresh.any():
            row = {int(v): q for q, v in enumerate(scene_ids)}
            ri = np.array([row[int(v)] for v in table.i[fresh]], np.int64)
            rj = np.array([row[int(v)] for v in table.j[fresh]], np.int64)
            d = positions[rj] - positions[ri]
            n0 = d / np.linalg.norm(d, axis=1)[:, None]
            state[fresh, 0:3] = n0
            state[fresh, 3:6] = n0
            state[fresh, 6] = 1.0
            state[fresh, 7:10] = 0.0
    from demwf_engine.bonds import group

    ids = np.column_stack([table.i, table.j]).astype(np.int64)
    flag = table.broken.astype(np.int64)
    opts = np.array([law, 1 if model.contact == "exclude" else 0], np.int64)
    out = np.zeros((nb, 8))
    if model.law == "harmonic":
        out[:, 6:8] = np.nan  # a central spring has no section: no stresses
    return group(ids, par, state, out, flag, opts, len(scene_ids))


# ------------------------------------------------------------------ quaternions (w, x, y, z)
def qmul(a, b):
    """Hamilton product of quaternion arrays (..., 4)."""
    a0, a1, a2, a3 = np.moveaxis(np.asarray(a, float), -1, 0)
    b0, b1, b2, b3 = np.moveaxis(np.asarray(b, float), -1, 0)
    return np.stack([a0 * b0 - a1 * b1 - a2 * b2 - a3 * b3, a0 * b1 + a1 * b0 + a2 * b3 - a3 * b2,
                     a0 * b2 - a1 * b3 + a2 * b0 + a3 * b1, a0 * b3 + a1 * b2 - a2 * b1 + a3 * b0], axis=-1)


def qconj(q):
    q = np.array(q, float)
    q[..., 1:] *= -1.0
    return q


def qrotate(q, v):
    """R(q) v for quaternion arrays (..., 4) and vectors (..., 3)."""
    vq = np.concatenate([np.zeros(np.shape(v)[:-1] + (1,)), v], axis=-1)
    return qmul(qmul(q, vq), qconj(q))[..., 1:]


def rebase_state(model: BondModel, ids, state, q_of_id):
    """The objective law's state re-expressed for particles whose orientations restart at identity.

    A run starts every particle at the identity orientation; at its end the bonds' reference directions and
    relative orientation are turned by the particles' final orientations ``q_of_id`` (id -> (4,)), so the
    next run (identity again) continues the same deformation.  Other laws' states are frame-free (returned).
    """
    if model.law != "objective" or not len(state):
        return state
    qi = np.array([q_of_id[int(a)] for a in ids[:, 0]])
    qj = np.array([q_of_id[int(b)] for b in ids[:, 1]])
    out = np.array(state, float)
    out[:, 0:3] = qrotate(qi, state[:, 0:3])
    out[:, 3:6] = qrotate(qj, state[:, 3:6])
    qd = qmul(qmul(qconj(qi), qj), qconj(state[:, 6:10]))  # deviation in i's frame
    qd_lab = qmul(qmul(qi, qd), qconj(qi))
    out[:, 6:10] = qconj(qd_lab)
    return out
