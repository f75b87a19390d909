"""The step loop of small scenes: a few spheres, one fused serial loop (no blocks, no parallel regions).

On two spheres the block sweep (:mod:`engine.sweep`) costs 1.5-2 us a step,
nearly all of it in calls: some 35 arrays handed down four call levels every
step (reference counts), the block's parameter fill, two parallel regions.
Here each step is one loop nest in one function: the contact law is
:func:`engine.kernels._contact` inlined (the scalar law the block sweep is
tested against), and the walls, body forces and integration are inlined too.
Only a neighbour rebuild (rare) and the bond pass (:func:`engine.bonds.forces`,
on one thread: its serial path, no parallel region) are calls.

The step is the block sweep's (:func:`engine.sweep.advance`): kick and drift,
walls moved, a rebuild when a particle or wall has moved half the skin, then
the forces summed in the sweep's order (external forces, bonds, each
particle's walls, the pairs in list order, body forces) and the second
half-kick.  The lists, the sweep state ``S`` and the histories are the block
kernel's, kept up to date by the same rebuild, so the two paths agree at
round-off (tests/test_small.py).  The cohesion radius (cohesion code 4) has no
scalar law: such scenes stay on the block sweep.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

from demwf_engine import bonds as BD
from demwf_engine import sweep as B
from demwf_engine.kernels import FAST, _contact, _wall_gap, periodic_lengths

#: scenes of at most this many particles take this loop: on the bench lattice the block sweep takes 2.35, 1.45,
#: 1.06, 1.01 and 0.94 times as long at 9, 27, 64, 125 and 216 spheres (docs/reports/reference-engine.md)
SMALL_N = 100


def takes(n: int, model) -> bool:
    """Whether a scene of ``n`` particles with the model flags ``model`` runs on this loop."""
    return n <= SMALL_N and int(model[1]) != 4


@njit(**FAST)
def advance(nsteps, step, dt, P, I, L, S, box, Wt, whist, wforce, mats, model, reset_on_sep, gravity, threads, Bd):
    """Advance ``nsteps`` velocity-Verlet steps; the arguments and the returns of :func:`engine.sweep.advance`
    (``threads`` is ignored: one thread)."""
    return _steps(nsteps, step, dt, P, I, L, S, box, Wt, whist, wforce, mats, model, reset_on_sep, gravity, Bd, False)


@njit(**FAST)
def setup_forces(P, I, L, S, box, Wt, whist, wforce, mats, model, reset_on_sep, gravity, dt, Bd):
    """A run's setup force evaluation (no history update, no integration), as :func:`engine.sweep.setup_forces`."""
    _steps(np.int64(1), np.int64(0), dt, P, I, L, S, box, Wt, whist, wforce, mats, model, reset_on_sep, gravity, Bd,
           True)


@njit(**FAST)
def _steps(nsteps, step, dt, P, I, L, S, box, Wt, whist, wforce, mats, model, reset_on_sep, gravity, Bd, setup):
    """The loop of :func:`advance`; with ``setup``, one force evaluation of the current state instead."""
    nbroken = 0
    nreb = 0
    bonded = Bd[0].shape[0] > 0
    quats = bonded and Bd[7][0] == 2
    external = P.shape[1] > 10
    lo, hi, per, skin, cell = box
    W, wkind, wtyp = Wt
    Lp, hL = periodic_lengths(lo, hi, per)
    Lx, Ly, Lz = Lp[0], Lp[1], Lp[2]
    hx, hy, hz = hL[0], hL[1], hL[2]
    tang, coh, rollm, limf, tred = model[0], model[1], model[2], model[3], model[4]
    rad, mass, typ, pmode, step0 = I[0], I[1], I[2], I[3], I[4]
    x = P[:, 0]  # views: a rebuild permutes the arrays in place
    wpt, wdir, wvel, wold = W[0], W[1], W[3], W[4]
    wrad, wlen = W[2][:, 0], W[2][:, 1]
    n = P.shape[0]
    nw = wkind.shape[0]
    gx, gy, gz, c = gravity[0], gravity[1], gravity[2], gravity[3]
    dtf = 0.5 * dt
    half_skin2 = 0.25 * skin * skin
    first, nbr, pk, hist, rollh, touch = L
    pwf, pwl = S[2], S[3]
    update = not setup
    for _ in range(nsteps):
        if setup:
            for i in range(n):
                for q in range(3):
                    P[i, 3, q] = 0.0
                    P[i, 4, q] = 0.0
        else:
            step += 1
        # first half-kick and drift (nve/sphere), prescribed motion (fix move linear)
        d2 = 0.0
        for i in range(n if update else 0):
            if pmode[i] != 1:
                dtfm = dtf / mass[i]
                dtir = dtf / 0.4 / (rad[i] * rad[i] * mass[i]) if pmode[i] == 0 else 0.0
                for q in range(3):
                    P[i, 1, q] += dtfm * P[i, 3, q]
                    P[i, 0, q] += dt * P[i, 1, q]
                    P[i, 2, q] += dtir * P[i, 4, q]
            else:
                delta = (step - step0[i]) * dt
                for q in range(3):
                    P[i, 0, q] = P[i, 6, q] + P[i, 5, q] * delta
                    P[i, 1, q] = P[i, 5, q]
            s2 = 0.0
            for q in range(3):
                P[i, 3, q] = 0.0
                P[i, 4, q] = 0.0
                dq = P[i, 0, q] - P[i, 7, q]
                s2 += dq * dq
            d2 = max(d2, s2)
        wmove = 0.0
        for w in range(nw if update else 0):
            s2 = 0.0
            for q in range(3):
                wpt[w, q] += wvel[w, q] * dt
                s2 += (wpt[w, q] - wold[w, q]) ** 2
            wmove = max(wmove, s2)
        if update and max(d2, wmove) > half_skin2:
            L, S, lost = B.rebuild(P, I, whist, L, box, Wt, np.int64(1), S, Bd)
            nreb += 1
            if lost >= 0:
                return step, L, S, nreb, lost, nbroken
            first, nbr, pk, hist, rollh, touch = L
            pwf, pwl = S[2], S[3]
        if quats and update:
            BD.rotate_quaternions(P, dt, np.int64(1))
        if external:
            for i in range(n):
                for q in range(3):
                    P[i, 3, q] += P[i, 10, q]
        if bonded:
            nbroken += BD.forces(P, I, Bd, Lp, hL, dt, update, step, first, nbr, pk, np.int64(1))
        # walls, particle by particle (the sweep's order)
        for w in range(nw):
            for q in range(3):
                wforce[w, q] = 0.0
        for e in range(pwf[n]):
            w = pwl[0, e]
            i = pwl[1, e]
            dx, dy, dz, dist, ok = _wall_gap(x, i, w, wkind, wpt, wdir, wrad, wlen)
            if not ok or dist >= rad[i] or dist == 0.0:
                for q in range(6):
                    whist[i, w, q] = 0.0
                continue
            ti = int(typ[i])
            tw = wtyp[w]
            (Fx, Fy, Fz, Tix, Tiy, Tiz, _a, _b, _c, h0, h1, h2, r0, r1, r2) = _contact(
                (dx, dy, dz, dist, rad[i], rad[i], 0.0),
                (P[i, 1, 0] - wvel[w, 0], P[i, 1, 1] - wvel[w, 1], P[i, 1, 2] - wvel[w, 2],
                 P[i, 2, 0], P[i, 2, 1], P[i, 2, 2], 0.0, 0.0, 0.0),
                rad[i], mass[i], (mats[0, ti, tw], mats[1, ti, tw], mats[2, ti, tw], mats[3, ti, tw], mats[4, ti, tw],
                                  mats[5, ti, tw], mats[6, ti, tw]),
                (tang, coh, rollm, limf, tred, True, update), dt,
                (whist[i, w, 0], whist[i, w, 1], whist[i, w, 2]), (whist[i, w, 3], whist[i, w, 4], whist[i, w, 5]))
            if tang == 1:
                whist[i, w, 0], whist[i, w, 1], whist[i, w, 2] = h0, h1, h2
            if rollm == 2:
                whist[i, w, 3], whist[i, w, 4], whist[i, w, 5] = r0, r1, r2
            P[i, 3, 0] += Fx
            P[i, 3, 1] += Fy
            P[i, 3, 2] += Fz
            P[i, 4, 0] += Tix
            P[i, 4, 1] += Tiy
            P[i, 4, 2] += Tiz
            wforce[w, 0] -= Fx
            wforce[w, 1] -= Fy
            wforce[w, 2] -= Fz
        # pairs, in list order
        for i in range(n):
            ti = int(typ[i])
            for k in range(first[i], first[i + 1]):
                j = nbr[k]
                dx = P[i, 0, 0] - P[j, 0, 0]
                dx = dx - Lx * (dx > hx) + Lx * (dx < -hx)
                dy = P[i, 0, 1] - P[j, 0, 1]
                dy = dy - Ly * (dy > hy) + Ly * (dy < -hy)
                dz = P[i, 0, 2] - P[j, 0, 2]
                dz = dz - Lz * (dz > hz) + Lz * (dz < -hz)
                rsq = dx * dx + dy * dy + dz * dz
                if rsq >= pk[k, 2]:  # (r_i + r_j)^2, or 0 for a pair held by an intact excluding bond
                    touch[k] = False
                    if reset_on_sep:
                        for q in range(3):
                            hist[k, q] = 0.0
                            rollh[k, q] = 0.0
                    continue
                touch[k] = True
                tj = int(typ[j])
                (Fx, Fy, Fz, Tix, Tiy, Tiz, Tjx, Tjy, Tjz, h0, h1, h2, r0, r1, r2) = _contact(
                    (dx, dy, dz, math.sqrt(rsq), rad[i] + rad[j], rad[i], rad[j]),
                    (P[i, 1, 0] - P[j, 1, 0], P[i, 1, 1] - P[j, 1, 1], P[i, 1, 2] - P[j, 1, 2],
                     P[i, 2, 0], P[i, 2, 1], P[i, 2, 2], P[j, 2, 0], P[j, 2, 1], P[j, 2, 2]),
                    pk[k, 0], pk[k, 1], (mats[0, ti, tj], mats[1, ti, tj], mats[2, ti, tj], mats[3, ti, tj],
                                         mats[4, ti, tj], mats[5, ti, tj], mats[6, ti, tj]),
                    (tang, coh, rollm, limf, tred, False, update), dt,
                    (hist[k, 0], hist[k, 1], hist[k, 2]), (rollh[k, 0], rollh[k, 1], rollh[k, 2]))
                if tang == 1:
                    hist[k, 0], hist[k, 1], hist[k, 2] = h0, h1, h2
                if rollm == 2:
                    rollh[k, 0], rollh[k, 1], rollh[k, 2] = r0, r1, r2
                P[i, 3, 0] += Fx
                P[i, 3, 1] += Fy
                P[i, 3, 2] += Fz
                P[j, 3, 0] -= Fx
                P[j, 3, 1] -= Fy
                P[j, 3, 2] -= Fz
                P[i, 4, 0] += Tix
                P[i, 4, 1] += Tiy
                P[i, 4, 2] += Tiz
                P[j, 4, 0] += Tjx
                P[j, 4, 1] += Tjy
                P[j, 4, 2] += Tjz
        # body forces, second half-kick
        for i in range(n):
            mi = mass[i]
            P[i, 3, 0] += mi * gx - c * P[i, 1, 0]
            P[i, 3, 1] += mi * gy - c * P[i, 1, 1]
            P[i, 3, 2] += mi * gz - c * P[i, 1, 2]
            if update and pmode[i] != 1:
                dtfm = dtf / mi
                dtir = dtf / 0.4 / (rad[i] * rad[i] * mi) if pmode[i] == 0 else 0.0
                for q in range(3):
                    P[i, 1, q] += dtfm * P[i, 3, q]
                    P[i, 2, q] += dtir * P[i, 4, q]
    return step, L, S, nreb, -1.0, nbroken
