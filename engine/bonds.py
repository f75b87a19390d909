"""Bond kernels of the reference engine: harmonic, parallel (incremental) and objective (total) bonds.

Plain arrays, SI units; nothing from demwf.  One bond joins particle rows
``a`` (``i``) and ``b`` (``j``); ``d = x_j - x_i`` (minimum image), ``L = |d|``,
``n = d / L``.  Sign convention (all three laws): the normal force ``F_n`` is
positive in tension; ``F`` below is the bond's force **on i** (on j: ``-F``)
and ``M`` its moment on i (on j: ``-M``), so a stretched bond pulls i toward
j.  The force acts at the contact point ``c`` on the line of centres,
``c - x_i = d r_i / (r_i + r_j)``, so each particle also gets the lever torque
``(c - x) x F`` and the pair's angular momentum is conserved.

Laws (``law``):

0. **harmonic** (LAMMPS/LIGGGHTS ``bond_style harmonic``, ``E = K (L - L0)^2``):
   ``F = k (L - L0) n`` with ``k = 2 K`` [N/m]; no shear, moments or breakage.
1. **parallel** (Potyondy & Cundall 2004, Int. J. Rock Mech. Min. Sci. 41,
   1329-1364, eq. 10-13; the source's incremental form): each step
   ``F_n += k_n v_n dt``, ``F_t += k_t v_t dt``, ``M_n += k_tw w_n dt``,
   ``M_t += k_b w_t dt`` with ``v`` the velocity of j's material point at c
   relative to i's (``v = v_j + w_j x (c - x_j) - v_i - w_i x (c - x_i)``,
   ``v_n = v . n``, ``v_t = v - v_n n``) and ``w = w_j - w_i`` split the same
   way; the stored shear force and bending moment are projected onto the
   current tangent plane every step (not rotated: the departure from frame
   indifference that tests measure).
2. **objective** (a total formulation in the spirit of Wang 2009, Granular
   Matter 11, 417, and LAMMPS ``bpm/rotational``): loads follow from the
   current positions and orientations against those at bonding.  With unit
   quaternions ``q`` (body -> lab), the bond direction at bonding in each
   body frame ``n0_i, n0_j`` and the relative orientation at bonding
   ``q_rel0 = q_i0^* q_j0``: the material points ``p_i = x_i + l_i R_i n0_i``,
   ``p_j = x_j - l_j R_j n0_j`` (``l_i = L0 r_i / (r_i + r_j)``) give the shear
   displacement ``u_t`` (the part of ``p_j - p_i`` normal to n) and
   ``F = k_n (L - L0) n + k_t u_t``; the rotation vector ``theta`` of
   ``q_d = (q_i^* q_j) q_rel0^*`` (in i's frame, turned into the lab frame by
   ``R_i``) splits into twist ``theta_n = theta . n`` and bending
   ``theta_t``: ``M = k_tw theta_n n + k_b theta_t``.  A rigid motion of the
   pair changes none of these; swapping i and j gives the same loads.

Breakage (laws 1 and 2; Potyondy & Cundall eq. 14 in the source's form):
``sigma = F_n / A + |M_t| r_b / B`` (B the bending inertia the caller
chose) and ``tau = |F_t| / A + c_tw |M_n| r_b / J``; the bond breaks at the
first step where ``sigma >= sigma_max`` (mode 1, tensile) or ``tau >=
tau_max`` (mode 2, shear; the larger ratio wins when both).

Arrays (grouped as ``Bd = (ids, rows, par, state, out, flag, step, opts, acc, pfirst, plist)``):

``ids`` (nb, 2) int64
    particle ids of i and j (rows follow the particles through rebuilds).
``rows`` (nb, 2) int64
    their current rows (:func:`update_rows`).
``par`` (12, nb)
    k_n [N/m], k_t [N/m], k_tw [N m/rad], k_b [N m/rad], L0 [m], r_b [m],
    A [m^2], B [m^4], J [m^4], c_tw [-], sigma_max [Pa], tau_max [Pa]: one row per
    field (:func:`group` transposes the (nb, 12) table), so that a block's laws read
    each field as a contiguous run of bonds, without a copy.
``state`` (10, nb)
    parallel: F_n [N], F_t (3) [N], M_n [N m], M_t (3) [N m];
    objective: n0_i (3), n0_j (3), q_rel0 (4); one row per field as ``par``.
``out`` (nb, 8)
    the last evaluation: F on j (3) [N], M on j (3) [N m] (without the lever
    torque), sigma [Pa], tau [Pa].
``flag`` (nb,) int64
    0 intact, 1 broke in tension, 2 in shear.
``step`` (nb,) int64
    step at which it broke (-1 intact).
``opts`` (2,) int64
    law, exclude (1: bonded pairs have no granular contact while the bond
    holds; 0: the contact acts beside the bond, as on LIGGGHTS).
``acc`` (nb, 9)
    the last evaluation's force on i, torque on i and torque on j (lever
    included) [N, N m]: the first pass writes them (each thread a contiguous
    range of bonds, in blocks of ``BLK``: a scalar gather of what the law
    reads of the particles into a flat block, the law in loops over the block
    and the bonds' field rows of ``par`` and ``state`` that Numba vectorises,
    a scalar write with the breakage test), the second adds them
    to the particles (each thread a range of particles, each particle its own
    bonds in ``plist`` order), so no two threads write one particle and the
    sums do not depend on the threads or the blocks (tests/test_bond_pass.py).
``pfirst`` (N + 1,), ``plist`` (2 nb,) int64
    each particle row's bonds (CSR, rebuilt with the rows): ``2 q + 0`` when
    it is bond q's i, ``2 q + 1`` when its j.

Orientations (law 2 only) are quaternions (w, x, y, z) in ``P[:, 8, 0:3]``
and ``P[:, 9, 0]``, advanced each step by :func:`rotate_quaternions` with
the half-step angular velocity (in chunks of ``ROT`` particles gathered into
a scratch, so that the update is vectorised).
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit, prange

from demwf_engine.kernels import FLAGS

NPAR = 12
NSTATE = 10
NOUT = 8


def empty():
    """A bond group with no bonds (the arrays' shapes for runs without bonds)."""
    return group(np.zeros((0, 2), np.int64), np.zeros((0, NPAR)), np.zeros((0, NSTATE)), np.zeros((0, NOUT)),
                 np.zeros(0, np.int64), np.zeros(2, np.int64), 0)


def group(ids, par, state, out, flag, opts, n: int):
    """The bond group of ``ids`` (nb, 2) with its parameters ``par`` (nb, NPAR), state ``state`` (nb, NSTATE),
    output and broken flags, for ``n`` particles (the rows, the accumulators and the particle-to-bond lists are
    allocated here).  The group holds the parameters and the state transposed, field by field (see ``par``)."""
    nb = ids.shape[0]
    return (ids, np.zeros((nb, 2), np.int64), np.ascontiguousarray(par.T), np.ascontiguousarray(state.T), out, flag,
            np.full(nb, -1, np.int64), opts, np.zeros((nb, 9)), np.zeros(n + 1, np.int64), np.zeros(2 * nb, np.int64))


@njit(**FLAGS)
def update_rows(I, Bd, first, nbr, pk):
    """After a rebuild: the bonds' current rows; with ``exclude`` the list entries of intact bonded pairs
    get a touch distance of 0 (never touching)."""
    ids, rows, par, state, out, flag, bstep, opts, acc, pfirst, plist = Bd
    nb = ids.shape[0]
    if nb == 0:
        return
    n = I.shape[1]
    m = 0
    for k in range(n):
        m = max(m, int(I[5, k]))
    rowmap = np.full(m + 1, -1, np.int64)
    for k in range(n):
        rowmap[int(I[5, k])] = k
    for q in range(nb):
        rows[q, 0] = rowmap[ids[q, 0]]
        rows[q, 1] = rowmap[ids[q, 1]]
    # each row's bonds (CSR), in bond order
    pfirst[:] = 0
    for q in range(nb):
        pfirst[rows[q, 0] + 1] += 1
        pfirst[rows[q, 1] + 1] += 1
    for k in range(n):
        pfirst[k + 1] += pfirst[k]
    fill = pfirst[:-1].copy()
    for q in range(nb):
        for e in range(2):
            r = rows[q, e]
            plist[fill[r]] = 2 * q + e
            fill[r] += 1
    if opts[1] == 1:
        for q in range(nb):
            if flag[q] == 0:
                _set_touch(rows[q, 0], rows[q, 1], first, nbr, pk, 0.0)


@njit(**FLAGS)
def _set_touch(a, b, first, nbr, pk, value):
    """Set the squared touch distance of the list entry of rows a, b (half list: the lower row holds it)."""
    i, j = min(a, b), max(a, b)
    for k in range(first[i], first[i + 1]):
        if nbr[k] == j:
            pk[k, 2] = value
            return


@njit(**FLAGS)
def external_forces(P):
    """Add the constant external force of every particle (``P[:, 10]``, when the array has that row)."""
    if P.shape[1] <= 10:
        return
    for i in range(P.shape[0]):
        for q in range(3):
            P[i, 3, q] += P[i, 10, q]


#: below this half-angle of a step's rotation the quaternion update takes the series of cos(h) and sin(h) / h to
#: h^8, whose first omitted terms, h^10 / 10! < 3e-27, are below the round-off (no libm call); above it, sin and cos
SERIES_H = 0.01


@njit(**FLAGS)
def rotate_quaternions(P, dt, threads):
    """q <- exp(w dt / 2) q for every particle (w the lab-frame angular velocity at the half step); a particle
    that does not spin keeps its quaternion bit for bit.  The half angle h = |w| dt / 2 of nearly every
    particle is below ``SERIES_H``: those take the series, the others sin and cos in a second loop.
    Each of ``threads`` threads takes a range of particles (one thread, or fewer than ``SERIAL``: no parallel
    region)."""
    n = P.shape[0]
    if threads == 1 or n < SERIAL:
        _rotate_range(np.int64(0), n, P, dt)
    else:
        _rotate_threads(P, dt, threads)


@njit(parallel=True, **FLAGS)
def _rotate_threads(P, dt, nt):
    n = P.shape[0]
    for t in prange(nt):
        _rotate_range(t * n // nt, (t + 1) * n // nt, P, dt)


#: particles per chunk of the quaternion update (its scratch of 7 x ROT floats stays in the L1 cache)
ROT = 128


@njit(**FLAGS)
def _rotate_range(i0, i1, P, dt):
    """:func:`rotate_quaternions` for the particle rows i0..i1, in chunks of ``ROT`` particles: the spins and
    quaternions gathered into a scratch, the series' update in a loop over it that Numba vectorises (the same
    operations as one particle at a time, so the same bits), the quaternions written back."""
    w = np.empty(7 * ROT)
    large = 0
    for s in range(i0, i1, ROT):
        large += _rotate_chunk(s, min(ROT, i1 - s), P, dt, w)
    if large == 0:
        return
    for i in range(i0, i1):
        wx, wy, wz = P[i, 2, 0], P[i, 2, 1], P[i, 2, 2]
        th = math.sqrt(wx * wx + wy * wy + wz * wz) * dt
        if 0.5 * th >= SERIES_H:
            s = math.sin(0.5 * th) / (th / dt)
            _turn(P, i, wx * s, wy * s, wz * s, math.cos(0.5 * th), False)


@njit(**FLAGS)
def _rotate_chunk(s, m, P, dt, w):
    """The series' update of rows s..s+m (a row that does not spin, or turns by ``SERIES_H`` or more, keeps its
    quaternion here); the number of the latter."""
    for k in range(m):
        i = s + k
        w[k], w[ROT + k], w[2 * ROT + k] = P[i, 2, 0], P[i, 2, 1], P[i, 2, 2]
        w[3 * ROT + k], w[4 * ROT + k], w[5 * ROT + k], w[6 * ROT + k] = P[i, 8, 0], P[i, 8, 1], P[i, 8, 2], P[i, 9, 0]
    large = 0
    for k in range(m):
        wx, wy, wz = w[k], w[ROT + k], w[2 * ROT + k]
        th = math.sqrt(wx * wx + wy * wy + wz * wz) * dt
        h2 = 0.25 * th * th
        c = 1.0 - 0.5 * h2 * (1.0 - h2 * (1.0 / 12.0) * (1.0 - h2 * (1.0 / 30.0) * (1.0 - h2 * (1.0 / 56.0))))
        sinc = 1.0 - h2 * (1.0 / 6.0) * (1.0 - h2 * 0.05 * (1.0 - h2 * (1.0 / 42.0) * (1.0 - h2 * (1.0 / 72.0))))
        sc = 0.5 * dt * sinc  # sin(h) / |w|
        big = 0.5 * th >= SERIES_H
        large += big
        keep = th == 0.0 or big
        w0, x0, y0, z0 = w[3 * ROT + k], w[4 * ROT + k], w[5 * ROT + k], w[6 * ROT + k]
        w1, x1, y1, z1 = _qturn(w0, x0, y0, z0, wx * sc, wy * sc, wz * sc, c)
        w[3 * ROT + k] = w0 if keep else w1
        w[4 * ROT + k] = x0 if keep else x1
        w[5 * ROT + k] = y0 if keep else y1
        w[6 * ROT + k] = z0 if keep else z1
    for k in range(m):
        i = s + k
        P[i, 8, 0], P[i, 8, 1], P[i, 8, 2], P[i, 9, 0] = w[3 * ROT + k], w[4 * ROT + k], w[5 * ROT + k], w[6 * ROT + k]
    return large


@njit(inline="always", **FLAGS)
def _turn(P, i, ax, ay, az, c, keep):
    """Particle i's quaternion times (c, ax, ay, az), normalised (``keep``: unchanged)."""
    w0, x0, y0, z0 = P[i, 8, 0], P[i, 8, 1], P[i, 8, 2], P[i, 9, 0]
    w1, x1, y1, z1 = _qturn(w0, x0, y0, z0, ax, ay, az, c)
    P[i, 8, 0] = w0 if keep else w1
    P[i, 8, 1] = x0 if keep else x1
    P[i, 8, 2] = y0 if keep else y1
    P[i, 9, 0] = z0 if keep else z1


@njit(inline="always", **FLAGS)
def _qturn(w0, x0, y0, z0, ax, ay, az, c):
    """(c, ax, ay, az) times the quaternion (w0, x0, y0, z0), normalised."""
    w1 = c * w0 - ax * x0 - ay * y0 - az * z0
    x1 = c * x0 + ax * w0 + ay * z0 - az * y0
    y1 = c * y0 - ax * z0 + ay * w0 + az * x0
    z1 = c * z0 + ax * y0 - ay * x0 + az * w0
    nq = 1.0 / math.sqrt(w1 * w1 + x1 * x1 + y1 * y1 + z1 * z1)
    return w1 * nq, x1 * nq, y1 * nq, z1 * nq


@njit(inline="always", **FLAGS)
def _qmul(a0, a1, a2, a3, b0, b1, b2, b3):
    return (a0 * b0 - a1 * b1 - a2 * b2 - a3 * b3, a0 * b1 + a1 * b0 + a2 * b3 - a3 * b2,
            a0 * b2 - a1 * b3 + a2 * b0 + a3 * b1, a0 * b3 + a1 * b2 - a2 * b1 + a3 * b0)


@njit(inline="always", **FLAGS)
def _rotate(q0, q1, q2, q3, vx, vy, vz):
    """R(q) v (q a unit quaternion)."""
    tx = 2.0 * (q2 * vz - q3 * vy)
    ty = 2.0 * (q3 * vx - q1 * vz)
    tz = 2.0 * (q1 * vy - q2 * vx)
    return (vx + q0 * tx + q2 * tz - q3 * ty, vy + q0 * ty + q3 * tx - q1 * tz, vz + q0 * tz + q1 * ty - q2 * tx)


#: bonds per block of the first pass (a block's fields stay in the L1 cache)
BLK = 64
#: float fields of a block (offsets in units of BLK): the gathered inputs, then what the law computes
(DX, DY, DZ, FI, VX, VY, VZ, WX, WY, WZ,
 S0, S1, S2, S3, S4, S5, S6, S7, QA0, QA1, QA2, QA3, QB0, QB1, QB2, QB3,
 NX, NY, NZ, FN, FTX, FTY, FTZ, MN, MX, MY, MZ, TBX, TBY, TBZ, FX, FY, FZ, SIG, TAU,
 D0, D1, D2, D3, TQ, TIX, TIY, TIZ, TJX, TJY, TJZ) = tuple(k * BLK for k in range(56))
NFIELD = 56
#: below this tan(theta / 2) (theta = 3.4 deg) the objective law's rotation angle comes from the series of
#: atan(t) / t to t^10, whose first omitted term, t^12 / 13 < 5e-20, is below the round-off (vectorised);
#: above it (or for a quaternion the series cannot take) from the arc tangent
SERIES_T = 0.03
#: fewer bonds (or particles) than this: the passes run serially (a parallel region costs more than they do)
SERIAL = 256


@njit(**FLAGS)
def forces(P, I, Bd, Lp, hL, dt, update, step, first, nbr, pk, threads):
    """Add every intact bond's force and torque to ``P[:, 3]`` and ``P[:, 4]``; returns the bonds broken now.

    ``update`` false (a run's setup): the incremental law applies its stored loads without an increment and no
    bond breaks.  ``first, nbr, pk``: the pair list, to restore the contact of a pair whose bond breaks when
    bonded pairs are excluded from contact.  Two passes (see ``acc``): the loads bond by bond, in blocks of
    ``BLK`` bonds (gather, the law's vectorised loops, write), each of ``threads`` threads a contiguous range of
    bonds; then the sums particle by particle, each thread a range of particles.  On one thread, or below
    ``SERIAL`` bonds (particles), a pass runs without a parallel region.  A bond's loads are the same
    operations in the same order whatever block or thread it falls in, so the result depends on neither.
    """
    nb = Bd[0].shape[0]
    if nb == 0:
        return 0
    if threads == 1 or nb < SERIAL:
        nbroken = _loads_range(np.int64(0), nb, np.empty(NFIELD * BLK), P, I, Bd, Lp, hL, dt, update, step, first, nbr, pk)
    else:
        nbroken = _loads_threads(P, I, Bd, Lp, hL, dt, update, step, first, nbr, pk, threads)
    if threads == 1 or P.shape[0] < SERIAL:
        _gather_range(np.int64(0), P.shape[0], P, Bd)
    else:
        _gather_threads(P, Bd, threads)
    return nbroken


@njit(parallel=True, **FLAGS)
def _gather_threads(P, Bd, nt):
    n = P.shape[0]
    for t in prange(nt):
        _gather_range(t * n // nt, (t + 1) * n // nt, P, Bd)


@njit(**FLAGS)
def _gather_range(i0, i1, P, Bd):
    """The second pass over particle rows i0..i1: each particle's bonds' loads, in ``plist`` order, added to its
    force and torque (i's end: +F and its torque; j's end: -F and its torque; no branch on the end)."""
    acc, pfirst, plist = Bd[8], Bd[9], Bd[10]
    for i in range(i0, i1):
        k0, k1 = pfirst[i], pfirst[i + 1]
        if k0 == k1:
            continue
        fx, fy, fz = P[i, 3, 0], P[i, 3, 1], P[i, 3, 2]
        tx, ty, tz = P[i, 4, 0], P[i, 4, 1], P[i, 4, 2]
        for k in range(k0, k1):
            e = plist[k]
            q = e >> 1
            j = e & 1
            sg = 1.0 - 2.0 * j
            o = 3 + 3 * j
            fx += sg * acc[q, 0]
            fy += sg * acc[q, 1]
            fz += sg * acc[q, 2]
            tx += acc[q, o]
            ty += acc[q, o + 1]
            tz += acc[q, o + 2]
        P[i, 3, 0], P[i, 3, 1], P[i, 3, 2] = fx, fy, fz
        P[i, 4, 0], P[i, 4, 1], P[i, 4, 2] = tx, ty, tz


@njit(parallel=True, **FLAGS)
def _loads_threads(P, I, Bd, Lp, hL, dt, update, step, first, nbr, pk, nt):
    """The first pass on ``nt`` threads, each over its contiguous range of bonds; the number broken now."""
    nb = Bd[0].shape[0]
    broke = np.zeros(nt, np.int64)
    for t in prange(nt):
        broke[t] = _loads_range(t * nb // nt, (t + 1) * nb // nt, np.empty(NFIELD * BLK), P, I, Bd, Lp, hL, dt,
                                update, step, first, nbr, pk)
    return broke.sum()


@njit(**FLAGS)
def _loads_range(q0, q1, b, P, I, Bd, Lp, hL, dt, update, step, first, nbr, pk):
    """The first pass over bonds q0..q1 in blocks of BLK (``b`` the block); the number broken now."""
    law = Bd[7][0]
    par, state = Bd[2], Bd[3]
    nbroken = 0
    for s in range(q0, q1, BLK):
        m = min(BLK, q1 - s)
        _gather(s, m, b, P, I[0], Bd, Lp, hL, law, update)
        _normal(s, m, b, par)
        if law == 1:
            _incremental(s, m, b, par, state, dt, update)
        elif law == 2:
            _rotations(s, m, b, state)
            _objective(s, m, b, par, state)
        _combine(s, m, b, par, law)
        nbroken += _write(s, m, b, I[0], Bd, law, update, step, first, nbr, pk)
    return nbroken


@njit(**FLAGS)
def _gather(s, m, b, P, rad, Bd, Lp, hL, law, update):
    """Bonds s..s+m into the block: the branch vector d = x_j - x_i (minimum image), i's share of the radius sum,
    and what the law reads of the particles (the parallel law: the velocity of j's material point at c
    relative to i's, and w_j - w_i; the objective law: the orientations).  The laws read the bonds'
    parameters and state from their field rows directly.  Harmonic bonds, which read little, take a loop of
    their own (without the minimum image when no side is periodic)."""
    rows = Bd[1]
    periodic = Lp[0] > 0.0 or Lp[1] > 0.0 or Lp[2] > 0.0
    if law == 0 and not periodic:  # the minimum image is the identity: x - 0 (x > h) + 0 (x < -h) = x
        for k in range(m):
            q = s + k
            a, c = rows[q, 0], rows[q, 1]
            b[DX + k] = P[c, 0, 0] - P[a, 0, 0]
            b[DY + k] = P[c, 0, 1] - P[a, 0, 1]
            b[DZ + k] = P[c, 0, 2] - P[a, 0, 2]
            b[FI + k] = rad[a] / (rad[a] + rad[c])
        return
    for k in range(m):
        q = s + k
        a, c = rows[q, 0], rows[q, 1]
        dx = P[c, 0, 0] - P[a, 0, 0]
        dx = dx - Lp[0] * (dx > hL[0]) + Lp[0] * (dx < -hL[0])
        dy = P[c, 0, 1] - P[a, 0, 1]
        dy = dy - Lp[1] * (dy > hL[1]) + Lp[1] * (dy < -hL[1])
        dz = P[c, 0, 2] - P[a, 0, 2]
        dz = dz - Lp[2] * (dz > hL[2]) + Lp[2] * (dz < -hL[2])
        fi = rad[a] / (rad[a] + rad[c])
        b[DX + k], b[DY + k], b[DZ + k], b[FI + k] = dx, dy, dz, fi
        if law == 1 and update:  # the velocity of j's material point at c relative to i's, and w_j - w_i
            cix, ciy, ciz = fi * dx, fi * dy, fi * dz  # c - x_i
            cjx, cjy, cjz = cix - dx, ciy - dy, ciz - dz  # c - x_j
            wix, wiy, wiz = P[a, 2, 0], P[a, 2, 1], P[a, 2, 2]
            wjx, wjy, wjz = P[c, 2, 0], P[c, 2, 1], P[c, 2, 2]
            b[VX + k] = P[c, 1, 0] + wjy * cjz - wjz * cjy - P[a, 1, 0] - (wiy * ciz - wiz * ciy)
            b[VY + k] = P[c, 1, 1] + wjz * cjx - wjx * cjz - P[a, 1, 1] - (wiz * cix - wix * ciz)
            b[VZ + k] = P[c, 1, 2] + wjx * cjy - wjy * cjx - P[a, 1, 2] - (wix * ciy - wiy * cix)
            b[WX + k], b[WY + k], b[WZ + k] = wjx - wix, wjy - wiy, wjz - wiz
        elif law == 2:
            b[QA0 + k], b[QA1 + k], b[QA2 + k], b[QA3 + k] = P[a, 8, 0], P[a, 8, 1], P[a, 8, 2], P[a, 9, 0]
            b[QB0 + k], b[QB1 + k], b[QB2 + k], b[QB3 + k] = P[c, 8, 0], P[c, 8, 1], P[c, 8, 2], P[c, 9, 0]


@njit(**FLAGS)
def _normal(s, m, b, par):
    """The unit normal and the harmonic normal force F_n = k_n (L - L0) (every law's start)."""
    kn, l0 = par[0, s:s + m], par[4, s:s + m]
    for k in range(m):
        dx, dy, dz = b[DX + k], b[DY + k], b[DZ + k]
        L = math.sqrt(dx * dx + dy * dy + dz * dz)
        b[NX + k], b[NY + k], b[NZ + k] = dx / L, dy / L, dz / L
        b[FN + k] = kn[k] * (L - l0[k])
        b[FTX + k] = b[FTY + k] = b[FTZ + k] = 0.0
        b[MN + k] = b[MX + k] = b[MY + k] = b[MZ + k] = 0.0


@njit(**FLAGS)
def _incremental(s, m, b, par, state, dt, update):
    """The parallel bond's stored loads plus their increments (``update``; without, the stored loads), with the
    shear force and the bending moment projected onto the current tangent plane, into the block."""
    g0, g1, g2, g3 = state[0, s:s + m], state[1, s:s + m], state[2, s:s + m], state[3, s:s + m]
    g4, g5, g6, g7 = state[4, s:s + m], state[5, s:s + m], state[6, s:s + m], state[7, s:s + m]
    if update:
        knr, ktr, ktwr, kbr = par[0, s:s + m], par[1, s:s + m], par[2, s:s + m], par[3, s:s + m]
        for k in range(m):
            nx, ny, nz = b[NX + k], b[NY + k], b[NZ + k]
            vx, vy, vz, wx, wy, wz = b[VX + k], b[VY + k], b[VZ + k], b[WX + k], b[WY + k], b[WZ + k]
            vn = vx * nx + vy * ny + vz * nz
            wn = wx * nx + wy * ny + wz * nz
            kn, kt, ktw, kb = knr[k], ktr[k], ktwr[k], kbr[k]
            _project(b, k, nx, ny, nz, g0[k] + kn * vn * dt, g1[k] + kt * (vx - vn * nx) * dt,
                     g2[k] + kt * (vy - vn * ny) * dt, g3[k] + kt * (vz - vn * nz) * dt, g4[k] + ktw * wn * dt,
                     g5[k] + kb * (wx - wn * nx) * dt, g6[k] + kb * (wy - wn * ny) * dt,
                     g7[k] + kb * (wz - wn * nz) * dt)
    else:
        for k in range(m):
            _project(b, k, b[NX + k], b[NY + k], b[NZ + k], g0[k], g1[k], g2[k], g3[k], g4[k], g5[k], g6[k], g7[k])


@njit(inline="always", **FLAGS)
def _project(b, k, nx, ny, nz, s0, s1, s2, s3, s4, s5, s6, s7):
    """The parallel bond's loads (F_n, F_t, M_n, M_t) into block slot k, F_t and M_t projected onto the plane
    normal to n; the state to store is the same loads (S0..S7)."""
    p = s1 * nx + s2 * ny + s3 * nz
    s1 -= p * nx
    s2 -= p * ny
    s3 -= p * nz
    p = s5 * nx + s6 * ny + s7 * nz
    s5 -= p * nx
    s6 -= p * ny
    s7 -= p * nz
    b[S0 + k], b[S1 + k], b[S2 + k], b[S3 + k] = s0, s1, s2, s3
    b[S4 + k], b[S5 + k], b[S6 + k], b[S7 + k] = s4, s5, s6, s7
    b[FN + k] = s0
    b[FTX + k], b[FTY + k], b[FTZ + k] = s1, s2, s3
    b[MN + k] = s4
    b[MX + k], b[MY + k], b[MZ + k] = s5, s6, s7


@njit(**FLAGS)
def _rotations(s, m, b, state):
    """The objective law's rotation since bonding, in i's frame: the rotation vector of q_d = (q_i^* q_j)
    q_rel0^*, angle in [0, pi].  With t = tan(theta / 2) = |q_d's vector| / q_d's scalar (sign made positive),
    theta / sin(theta / 2) = (2 / cos(theta / 2)) atan(t) / t: the series below ``SERIES_T`` in a vectorised
    loop, the arc tangent in a second loop for the rest."""
    p0, p1, p2, p3 = state[6, s:s + m], state[7, s:s + m], state[8, s:s + m], state[9, s:s + m]
    for k in range(m):
        qa0, qa1, qa2, qa3 = b[QA0 + k], b[QA1 + k], b[QA2 + k], b[QA3 + k]
        r0, r1, r2, r3 = _qmul(qa0, -qa1, -qa2, -qa3, b[QB0 + k], b[QB1 + k], b[QB2 + k], b[QB3 + k])
        d0, d1, d2, d3 = _qmul(r0, r1, r2, r3, p0[k], -p1[k], -p2[k], -p3[k])
        sg = -1.0 if d0 < 0.0 else 1.0
        d0, d1, d2, d3 = sg * d0, sg * d1, sg * d2, sg * d3
        t = math.sqrt(d1 * d1 + d2 * d2 + d3 * d3) / d0
        t2 = t * t
        f = 2.0 / d0 * (1.0 - t2 * (1.0 / 3.0 - t2 * (0.2 - t2 * (1.0 / 7.0 - t2 * (1.0 / 9.0 - t2 / 11.0)))))
        b[TBX + k], b[TBY + k], b[TBZ + k] = f * d1, f * d2, f * d3
        b[D0 + k], b[D1 + k], b[D2 + k], b[D3 + k], b[TQ + k] = d0, d1, d2, d3, t
    for k in range(m):
        if not b[TQ + k] < SERIES_T:  # d0 >= 0 already; a unit quaternion here has |d| > 0.03
            d1, d2, d3 = b[D1 + k], b[D2 + k], b[D3 + k]
            sd = math.sqrt(d1 * d1 + d2 * d2 + d3 * d3)
            f = 2.0 * math.atan2(sd, b[D0 + k]) / sd
            b[TBX + k], b[TBY + k], b[TBZ + k] = f * d1, f * d2, f * d3


@njit(**FLAGS)
def _objective(s, m, b, par, state):
    """The objective law's shear force (the material points' offset normal to n) and moments (the rotation
    vector split into twist and bending)."""
    ktr, ktwr, kbr, l0 = par[1, s:s + m], par[2, s:s + m], par[3, s:s + m], par[4, s:s + m]
    g0, g1, g2, g3, g4, g5 = (state[0, s:s + m], state[1, s:s + m], state[2, s:s + m], state[3, s:s + m],
                              state[4, s:s + m], state[5, s:s + m])
    for k in range(m):
        nx, ny, nz, fi = b[NX + k], b[NY + k], b[NZ + k], b[FI + k]
        qa0, qa1, qa2, qa3 = b[QA0 + k], b[QA1 + k], b[QA2 + k], b[QA3 + k]
        nix, niy, niz = _rotate(qa0, qa1, qa2, qa3, g0[k], g1[k], g2[k])
        njx, njy, njz = _rotate(b[QB0 + k], b[QB1 + k], b[QB2 + k], b[QB3 + k], g3[k], g4[k], g5[k])
        L0 = l0[k]
        li = fi * L0
        lj = L0 - li
        ux = b[DX + k] - li * nix - lj * njx
        uy = b[DY + k] - li * niy - lj * njy
        uz = b[DZ + k] - li * niz - lj * njz
        un = ux * nx + uy * ny + uz * nz
        kt = ktr[k]
        b[FTX + k], b[FTY + k], b[FTZ + k] = kt * (ux - un * nx), kt * (uy - un * ny), kt * (uz - un * nz)
        tx, ty, tz = _rotate(qa0, qa1, qa2, qa3, b[TBX + k], b[TBY + k], b[TBZ + k])
        tn = tx * nx + ty * ny + tz * nz
        b[MN + k] = ktwr[k] * tn
        kb = kbr[k]
        b[MX + k], b[MY + k], b[MZ + k] = kb * (tx - tn * nx), kb * (ty - tn * ny), kb * (tz - tn * nz)


@njit(**FLAGS)
def _combine(s, m, b, par, law):
    """F = F_n n + F_t, the twist added to the moment, and (laws with a section) the stresses sigma and tau."""
    for k in range(m):
        nx, ny, nz, Fn, Mn = b[NX + k], b[NY + k], b[NZ + k], b[FN + k], b[MN + k]
        Fx, Fy, Fz = Fn * nx + b[FTX + k], Fn * ny + b[FTY + k], Fn * nz + b[FTZ + k]
        Mx, My, Mz = b[MX + k] + Mn * nx, b[MY + k] + Mn * ny, b[MZ + k] + Mn * nz
        b[FX + k], b[FY + k], b[FZ + k] = Fx, Fy, Fz
        b[MX + k], b[MY + k], b[MZ + k] = Mx, My, Mz
        fi, dx, dy, dz = b[FI + k], b[DX + k], b[DY + k], b[DZ + k]
        cix, ciy, ciz = fi * dx, fi * dy, fi * dz  # c - x_i
        cjx, cjy, cjz = cix - dx, ciy - dy, ciz - dz  # c - x_j
        b[TIX + k] = Mx + ciy * Fz - ciz * Fy  # the torques with the lever
        b[TIY + k] = My + ciz * Fx - cix * Fz
        b[TIZ + k] = Mz + cix * Fy - ciy * Fx
        b[TJX + k] = -Mx - (cjy * Fz - cjz * Fy)
        b[TJY + k] = -My - (cjz * Fx - cjx * Fz)
        b[TJZ + k] = -Mz - (cjx * Fy - cjy * Fx)
    if law > 0:
        rbr, ar, b4r, j4r, ctwr = par[5, s:s + m], par[6, s:s + m], par[7, s:s + m], par[8, s:s + m], par[9, s:s + m]
        for k in range(m):
            nx, ny, nz, Fn, Mn = b[NX + k], b[NY + k], b[NZ + k], b[FN + k], b[MN + k]
            Mx, My, Mz = b[MX + k], b[MY + k], b[MZ + k]
            Ftx, Fty, Ftz = b[FTX + k], b[FTY + k], b[FTZ + k]
            A, rb = ar[k], rbr[k]
            Mt = math.sqrt((Mx - Mn * nx) ** 2 + (My - Mn * ny) ** 2 + (Mz - Mn * nz) ** 2)
            b[SIG + k] = Fn / A + Mt * rb / b4r[k]
            b[TAU + k] = math.sqrt(Ftx * Ftx + Fty * Fty + Ftz * Ftz) / A + ctwr[k] * abs(Mn) * rb / j4r[k]


@njit(**FLAGS)
def _write(s, m, b, rad, Bd, law, update, step, first, nbr, pk):
    """The block's loads into ``out`` and ``acc`` (lever torques added), the incremental state back, and the
    breakage test (``update``, laws with strengths); the number broken now."""
    par, state, out, flag, bstep, opts, acc = Bd[2], Bd[3], Bd[4], Bd[5], Bd[6], Bd[7], Bd[8]
    rows = Bd[1]
    nbroken = 0
    for k in range(m):
        q = s + k
        if flag[q] != 0:
            for c in range(9):
                acc[q, c] = 0.0
            continue
        if law == 1:
            for f in range(8):
                state[f, q] = b[S0 + f * BLK + k]
        Fx, Fy, Fz = b[FX + k], b[FY + k], b[FZ + k]
        Mx, My, Mz = b[MX + k], b[MY + k], b[MZ + k]
        if law > 0:
            sigma, tau = b[SIG + k], b[TAU + k]
            out[q, 6], out[q, 7] = sigma, tau
            # sigma / sigma_max >= 1 exactly when sigma >= sigma_max (a correctly rounded quotient of positive
            # numbers), so the ratios are computed for a breaking bond only
            if update and (sigma >= par[10, q] or tau >= par[11, q]):
                rs, rt = sigma / par[10, q], tau / par[11, q]
                flag[q] = 1 if rs >= rt else 2
                bstep[q] = step
                nbroken += 1
                if opts[1] == 1:
                    a, c = rows[q, 0], rows[q, 1]
                    rsum = rad[a] + rad[c]
                    _set_touch(a, c, first, nbr, pk, rsum * rsum)
                for c in range(9):
                    acc[q, c] = 0.0
                continue
        out[q, 0], out[q, 1], out[q, 2] = -Fx, -Fy, -Fz
        out[q, 3], out[q, 4], out[q, 5] = -Mx, -My, -Mz
        acc[q, 0], acc[q, 1], acc[q, 2] = Fx, Fy, Fz
        acc[q, 3], acc[q, 4], acc[q, 5] = b[TIX + k], b[TIY + k], b[TIZ + k]
        acc[q, 6], acc[q, 7], acc[q, 8] = b[TJX + k], b[TJY + k], b[TJZ + k]
    return nbroken
