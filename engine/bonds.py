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
``par`` (nb, 12)
    k_n [N/m], k_t [N/m], k_tw [N m/rad], k_b [N m/rad], L0 [m], r_b [m],
    A [m^2], B [m^4], J [m^4], c_tw [-], sigma_max [Pa], tau_max [Pa].
``state`` (nb, 10)
    parallel: F_n [N], F_t (3) [N], M_n [N m], M_t (3) [N m];
    objective: n0_i (3), n0_j (3), q_rel0 (4).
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
    included) [N, N m]: the first pass writes them (threads over bonds, each
    bond its own row), the second adds them to the particles (threads over
    particles, each particle its own bonds in ``plist`` order), so no two
    threads write one particle and the sums do not depend on the threads.
``pfirst`` (N + 1,), ``plist`` (2 nb,) int64
    each particle row's bonds (CSR, rebuilt with the rows): ``2 q + 0`` when
    it is bond q's i, ``2 q + 1`` when its j.

Orientations (law 2 only) are quaternions (w, x, y, z) in ``P[:, 8, 0:3]``
and ``P[:, 9, 0]``, advanced each step by :func:`rotate_quaternions` with
the half-step angular velocity.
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
    """The bond group of ``ids`` (nb, 2) with its parameters, state, output and broken flags, for ``n``
    particles (the rows, the accumulators and the particle-to-bond lists are allocated here)."""
    nb = ids.shape[0]
    return (ids, np.zeros((nb, 2), np.int64), par, state, out, flag, np.full(nb, -1, np.int64), opts,
            np.zeros((nb, 9)), np.zeros(n + 1, np.int64), np.zeros(2 * nb, np.int64))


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


@njit(parallel=True, **FLAGS)
def rotate_quaternions(P, dt):
    """q <- exp(w dt / 2) q for every particle (w the lab-frame angular velocity at the half step)."""
    for i in prange(P.shape[0]):
        wx, wy, wz = P[i, 2, 0], P[i, 2, 1], P[i, 2, 2]
        th = math.sqrt(wx * wx + wy * wy + wz * wz) * dt
        if th == 0.0:
            continue
        s = math.sin(0.5 * th) / (th / dt)
        c = math.cos(0.5 * th)
        ax, ay, az = wx * s, wy * s, wz * s
        w0, x0, y0, z0 = P[i, 8, 0], P[i, 8, 1], P[i, 8, 2], P[i, 9, 0]
        w1 = c * w0 - ax * x0 - ay * y0 - az * z0
        x1 = c * x0 + ax * w0 + ay * z0 - az * y0
        y1 = c * y0 - ax * z0 + ay * w0 + az * x0
        z1 = c * z0 + ax * y0 - ay * x0 + az * w0
        nq = 1.0 / math.sqrt(w1 * w1 + x1 * x1 + y1 * y1 + z1 * z1)
        P[i, 8, 0], P[i, 8, 1], P[i, 8, 2], P[i, 9, 0] = w1 * nq, x1 * nq, y1 * nq, z1 * nq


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


@njit(inline="always", **FLAGS)
def _rotation_vector(q0, q1, q2, q3):
    """The rotation vector (axis times angle, angle in [0, pi]) of a unit quaternion."""
    if q0 < 0.0:
        q0, q1, q2, q3 = -q0, -q1, -q2, -q3
    s = math.sqrt(q1 * q1 + q2 * q2 + q3 * q3)
    if s < 1e-12:
        return 2.0 * q1, 2.0 * q2, 2.0 * q3  # small angle: 2 sin(t/2) ~ t
    f = 2.0 * math.atan2(s, q0) / s
    return f * q1, f * q2, f * q3


@njit(**FLAGS)
def forces(P, I, Bd, Lp, hL, dt, update, step, first, nbr, pk):
    """Add every intact bond's force and torque to ``P[:, 3]`` and ``P[:, 4]``; returns the bonds broken now.

    ``update`` false (a run's setup): the incremental law applies its stored loads without an increment and no
    bond breaks.  ``first, nbr, pk``: the pair list, to restore the contact of a pair whose bond breaks when
    bonded pairs are excluded from contact.  Two passes (see ``acc``): the loads bond by bond, then the sums
    particle by particle, each over threads.
    """
    if Bd[0].shape[0] == 0:
        return 0
    nbroken = _loads(P, I, Bd, Lp, hL, dt, update, step, first, nbr, pk)
    _gather(P, Bd)
    return nbroken


@njit(parallel=True, **FLAGS)
def _gather(P, Bd):
    acc, pfirst, plist = Bd[8], Bd[9], Bd[10]
    for i in prange(P.shape[0]):
        for k in range(pfirst[i], pfirst[i + 1]):
            e = plist[k]
            q = e >> 1
            if e & 1:
                for c in range(3):
                    P[i, 3, c] -= acc[q, c]
                    P[i, 4, c] += acc[q, 6 + c]
            else:
                for c in range(3):
                    P[i, 3, c] += acc[q, c]
                    P[i, 4, c] += acc[q, 3 + c]


@njit(parallel=True, **FLAGS)
def _loads(P, I, Bd, Lp, hL, dt, update, step, first, nbr, pk):
    """The first pass: every bond's loads into ``acc`` (zeros for a broken bond); the number broken now."""
    ids, rows, par, state, out, flag, bstep, opts, acc = Bd[0], Bd[1], Bd[2], Bd[3], Bd[4], Bd[5], Bd[6], Bd[7], Bd[8]
    law = opts[0]
    nbroken = 0
    rad = I[0]
    for q in prange(ids.shape[0]):
        if flag[q] != 0:
            for c in range(9):
                acc[q, c] = 0.0
            continue
        a, b = rows[q, 0], rows[q, 1]
        dx = P[b, 0, 0] - P[a, 0, 0]
        dx = dx - Lp[0] * (dx > hL[0]) + Lp[0] * (dx < -hL[0])
        dy = P[b, 0, 1] - P[a, 0, 1]
        dy = dy - Lp[1] * (dy > hL[1]) + Lp[1] * (dy < -hL[1])
        dz = P[b, 0, 2] - P[a, 0, 2]
        dz = dz - Lp[2] * (dz > hL[2]) + Lp[2] * (dz < -hL[2])
        L = math.sqrt(dx * dx + dy * dy + dz * dz)
        nx, ny, nz = dx / L, dy / L, dz / L
        kn, kt, ktw, kb, L0 = par[q, 0], par[q, 1], par[q, 2], par[q, 3], par[q, 4]
        fi = rad[a] / (rad[a] + rad[b])
        cix, ciy, ciz = fi * dx, fi * dy, fi * dz  # c - x_i
        cjx, cjy, cjz = cix - dx, ciy - dy, ciz - dz  # c - x_j
        Mx = My = Mz = 0.0
        Fn = kn * (L - L0)
        Ftx = Fty = Ftz = 0.0
        Mn = 0.0
        if law == 1:
            s = state[q]
            if update:
                wix, wiy, wiz = P[a, 2, 0], P[a, 2, 1], P[a, 2, 2]
                wjx, wjy, wjz = P[b, 2, 0], P[b, 2, 1], P[b, 2, 2]
                vx = P[b, 1, 0] + wjy * cjz - wjz * cjy - P[a, 1, 0] - (wiy * ciz - wiz * ciy)
                vy = P[b, 1, 1] + wjz * cjx - wjx * cjz - P[a, 1, 1] - (wiz * cix - wix * ciz)
                vz = P[b, 1, 2] + wjx * cjy - wjy * cjx - P[a, 1, 2] - (wix * ciy - wiy * cix)
                vn = vx * nx + vy * ny + vz * nz
                wx, wy, wz = wjx - wix, wjy - wiy, wjz - wiz
                wn = wx * nx + wy * ny + wz * nz
                s[0] += kn * vn * dt
                s[1] += kt * (vx - vn * nx) * dt
                s[2] += kt * (vy - vn * ny) * dt
                s[3] += kt * (vz - vn * nz) * dt
                s[4] += ktw * wn * dt
                s[5] += kb * (wx - wn * nx) * dt
                s[6] += kb * (wy - wn * ny) * dt
                s[7] += kb * (wz - wn * nz) * dt
            # keep the stored shear force and bending moment in the current tangent plane
            p = s[1] * nx + s[2] * ny + s[3] * nz
            s[1] -= p * nx
            s[2] -= p * ny
            s[3] -= p * nz
            p = s[5] * nx + s[6] * ny + s[7] * nz
            s[5] -= p * nx
            s[6] -= p * ny
            s[7] -= p * nz
            Fn = s[0]
            Ftx, Fty, Ftz = s[1], s[2], s[3]
            Mn = s[4]
            Mx, My, Mz = s[5], s[6], s[7]
        elif law == 2:
            s = state[q]
            qa0, qa1, qa2, qa3 = P[a, 8, 0], P[a, 8, 1], P[a, 8, 2], P[a, 9, 0]
            qb0, qb1, qb2, qb3 = P[b, 8, 0], P[b, 8, 1], P[b, 8, 2], P[b, 9, 0]
            nix, niy, niz = _rotate(qa0, qa1, qa2, qa3, s[0], s[1], s[2])
            njx, njy, njz = _rotate(qb0, qb1, qb2, qb3, s[3], s[4], s[5])
            li = fi * L0
            lj = L0 - li
            ux = dx - li * nix - lj * njx
            uy = dy - li * niy - lj * njy
            uz = dz - li * niz - lj * njz
            un = ux * nx + uy * ny + uz * nz
            Ftx, Fty, Ftz = kt * (ux - un * nx), kt * (uy - un * ny), kt * (uz - un * nz)
            # relative rotation since bonding, in i's frame: q_d = (q_i^* q_j) q_rel0^*
            r0, r1, r2, r3 = _qmul(qa0, -qa1, -qa2, -qa3, qb0, qb1, qb2, qb3)
            d0, d1, d2, d3 = _qmul(r0, r1, r2, r3, s[6], -s[7], -s[8], -s[9])
            tbx, tby, tbz = _rotation_vector(d0, d1, d2, d3)
            tx, ty, tz = _rotate(qa0, qa1, qa2, qa3, tbx, tby, tbz)
            tn = tx * nx + ty * ny + tz * nz
            Mn = ktw * tn
            Mx, My, Mz = kb * (tx - tn * nx), kb * (ty - tn * ny), kb * (tz - tn * nz)
        Fx, Fy, Fz = Fn * nx + Ftx, Fn * ny + Fty, Fn * nz + Ftz
        Mx += Mn * nx
        My += Mn * ny
        Mz += Mn * nz
        if law > 0:
            A, rb, B, J = par[q, 6], par[q, 5], par[q, 7], par[q, 8]
            Mt = math.sqrt((Mx - Mn * nx) ** 2 + (My - Mn * ny) ** 2 + (Mz - Mn * nz) ** 2)
            sigma = Fn / A + Mt * rb / B
            tau = math.sqrt(Ftx * Ftx + Fty * Fty + Ftz * Ftz) / A + par[q, 9] * abs(Mn) * rb / J
            out[q, 6], out[q, 7] = sigma, tau
            if update:
                rs, rt = sigma / par[q, 10], tau / par[q, 11]
                if rs >= 1.0 or rt >= 1.0:
                    flag[q] = 1 if rs >= rt else 2
                    bstep[q] = step
                    nbroken += 1
                    if opts[1] == 1:
                        rsum = rad[a] + rad[b]
                        _set_touch(a, b, first, nbr, pk, rsum * rsum)
                    for c in range(9):
                        acc[q, c] = 0.0
                    continue
        out[q, 0], out[q, 1], out[q, 2] = -Fx, -Fy, -Fz
        out[q, 3], out[q, 4], out[q, 5] = -Mx, -My, -Mz
        acc[q, 0], acc[q, 1], acc[q, 2] = Fx, Fy, Fz
        acc[q, 3] = Mx + ciy * Fz - ciz * Fy
        acc[q, 4] = My + ciz * Fx - cix * Fz
        acc[q, 5] = Mz + cix * Fy - ciy * Fx
        acc[q, 6] = -Mx - (cjy * Fz - cjz * Fy)
        acc[q, 7] = -My - (cjz * Fx - cjx * Fz)
        acc[q, 8] = -Mz - (cjx * Fy - cjy * Fx)
    return nbroken
