"""Numba kernels of the reference engine: contact laws, neighbour lists, integration.

Everything here is plain arrays and scalars (float64, int64); no Python objects
in any loop.  The contact laws reproduce LIGGGHTS-PUBLIC 3.8.0 as coded in
``surface_model_default.h``, ``normal_model_hertz.h``, ``cohesion_model_sjkr.h``,
``cohesion_model_sjkr2.h``, ``tangential_model_history.h``,
``tangential_model_no_history.h``, ``rolling_model_cdt.h`` and
``rolling_model_epsd2.h`` (summarised in docs/reports/physics.md),
including the details that differ from textbook Hertz–Mindlin:

* damping acts on the half-step velocity that the force evaluation sees;
* the Coulomb cap sees Hertz + damping without cohesion (unless
  ``tangential_reduce``), scales the spring force with no damping and resets
  the spring to ``-Ft/kt`` (only when the history updates: not in a run's
  setup evaluation);
* the tangential spring is projected onto the tangent plane, not rotated;
* a pair that separates keeps its (stale) history until the next neighbour
  rebuild, where only pairs that touched at the last force evaluation keep
  theirs; primitive-wall history is zeroed on separation.

Model codes: tangential 0 = no_history, 1 = history; cohesion 0 none,
1 sjkr (lens area), 2 sjkr2 (4 pi R* d), 3 doubled (lens area at 2d);
rolling 0 none, 1 cdt, 2 epsd2.  Wall kinds: 0 plane, 1 cylinder.
"""

from __future__ import annotations

import math

import numba as nb
import numpy as np
from numba import njit, prange

SQRT56 = math.sqrt(5.0 / 6.0)
FLAGS = dict(cache=True, fastmath=False, error_model="numpy")
#: the contact loops: FMA contraction and reassociation (round-off level, 1e-16) but no
#: finite-math assumptions, so NaN/inf still propagate to the output checks
FAST = dict(cache=True, fastmath={"contract", "arcp", "reassoc", "nsz", "afn"}, error_model="numpy")


# --------------------------------------------------------------- geometry
@njit(inline="always", **FLAGS)
def _min_image(d, L, per):
    if per and d > 0.5 * L:
        return d - L
    if per and d < -0.5 * L:
        return d + L
    return d


@njit(**FLAGS)
def wrap_positions(x, lo, hi, per):
    """Map particles back into the periodic box (as LAMMPS does at a rebuild)."""
    n = x.shape[0]
    for k in range(3):
        if per[k]:
            L = hi[k] - lo[k]
            for i in range(n):
                if x[i, k] < lo[k]:
                    x[i, k] += L
                elif x[i, k] >= hi[k]:
                    x[i, k] -= L


@njit(**FLAGS)
def outside_box(x, lo, hi, per):
    """Index of a particle outside a non-periodic box side, or -1."""
    for i in range(x.shape[0]):
        for k in range(3):
            if not per[k] and (x[i, k] < lo[k] or x[i, k] > hi[k]):
                return i
    return -1


# --------------------------------------------------------- neighbour lists
@njit(**FLAGS)
def cell_order(x, lo, hi, cell):
    """Particle order sorted by cell (counting sort) and the cell grid shape."""
    n = x.shape[0]
    nc = np.empty(3, np.int64)
    for k in range(3):
        nc[k] = max(1, int((hi[k] - lo[k]) / cell))
    cid = np.empty(n, np.int64)
    for i in range(n):
        c = 0
        for k in range(3):
            ck = int((x[i, k] - lo[k]) / (hi[k] - lo[k]) * nc[k])
            ck = min(max(ck, 0), nc[k] - 1)
            c = c * nc[k] + ck
        cid[i] = c
    ncell = nc[0] * nc[1] * nc[2]
    start = np.zeros(ncell + 1, np.int64)
    for i in range(n):
        start[cid[i] + 1] += 1
    for c in range(ncell):
        start[c + 1] += start[c]
    fill = start[:-1].copy()
    order = np.empty(n, np.int64)
    for i in range(n):
        order[fill[cid[i]]] = i
        fill[cid[i]] += 1
    return order, cid, start, nc


@njit(**FLAGS)
def _cell(c, off, n, per):
    """Neighbour cell index along one axis, or -1 if outside a wall-bounded box."""
    if n < 3:
        return off  # all cells along this axis are visited once
    g = c + off
    if g < 0 or g >= n:
        if not per:
            return -1
        g = g % n
    return g


@njit(**FLAGS)
def periodic_lengths(lo, hi, per):
    """(L, L/2) per axis for the branch-free minimum image; (0, inf) along non-periodic axes."""
    Lp = np.zeros(3)
    hL = np.full(3, np.inf)
    for k in range(3):
        if per[k]:
            Lp[k] = hi[k] - lo[k]
            hL[k] = 0.5 * Lp[k]
    return Lp, hL


#: neighbour builds of fewer particles stay on the calling thread (a parallel region costs 10-30 us)
PARALLEL_BUILD_N = 2000


@njit(**FLAGS)
def build_pairs(x, rad, lo, hi, per, skin, cid, start, nc, threads):
    """Half neighbour list (CSR by i, j > i) of pairs closer than r_i + r_j + skin; rows sorted by j.

    Particles must already be sorted by cell (``cid`` non-decreasing, z the fastest cell axis).  The
    particles are split into one contiguous range per thread (:func:`_rows`, on ``threads`` threads from
    ``PARALLEL_BUILD_N`` particles on); each range's rows go into its own buffer, sized generously and
    doubled if a range overflows it, then the buffers are joined in order, so the list does not depend on
    the number of threads.  (``threads`` is an argument: ``numba.get_num_threads()`` in compiled code
    would make every caller uncachable.)
    """
    n = x.shape[0]
    nt = max(1, threads) if n >= PARALLEL_BUILD_N else 1
    bounds = np.empty(nt + 1, np.int64)
    for t in range(nt + 1):
        bounds[t] = t * n // nt
    cap = 16 * ((n + nt - 1) // nt) + 64
    cnt = np.zeros(n, np.int64)
    used = np.zeros(nt, np.int64)
    while True:
        buf = np.empty((nt, cap), np.int64)
        if nt == 1:
            used[0] = _rows(0, n, x, rad, lo, hi, per, skin, cid, start, nc, buf[0], cnt)
        else:
            _rows_threads(bounds, x, rad, lo, hi, per, skin, cid, start, nc, buf, cnt, used)
        if used.max() <= cap:
            break
        cap = 2 * used.max()
    first = np.zeros(n + 1, np.int64)
    for i in range(n):
        first[i + 1] = first[i] + cnt[i]
    nbr = np.empty(first[n], np.int64)
    for t in range(nt):
        a = first[bounds[t]]
        nbr[a:a + used[t]] = buf[t, :used[t]]
    return first, nbr


@njit(parallel=True, **FLAGS)
def _rows_threads(bounds, x, rad, lo, hi, per, skin, cid, start, nc, buf, cnt, used):
    for t in prange(bounds.shape[0] - 1):
        used[t] = _rows(bounds[t], bounds[t + 1], x, rad, lo, hi, per, skin, cid, start, nc, buf[t], cnt)


@njit(**FLAGS)
def _rows(i0, i1, x, rad, lo, hi, per, skin, cid, start, nc, out, cnt):
    """The rows of particles i0..i1-1 into ``out`` (their lengths into ``cnt``); returns the entries found,
    which may exceed ``out``'s length (then only counted: the caller retries with a larger buffer).

    The neighbour cells along z of one (x, y) column are consecutive cells, so their particles are one
    contiguous index range, scanned at once (unless it wraps around a periodic z side); only j > i is
    scanned (a cell before i's holds only j < i).
    """
    Lp, hL = periodic_lengths(lo, hi, per)
    Lx, Ly, Lz = Lp[0], Lp[1], Lp[2]
    hx, hy, hz = hL[0], hL[1], hL[2]
    # unique neighbour-cell offsets per axis (fewer than 3 cells: no duplicates)
    offs = np.zeros((3, 3), np.int64)
    noff = np.empty(3, np.int64)
    for k in range(3):
        if nc[k] >= 3:
            offs[k, 0], offs[k, 1], offs[k, 2] = -1, 0, 1
            noff[k] = 3
        elif nc[k] == 2:
            offs[k, 0], offs[k, 1] = 0, 1
            noff[k] = 2
        else:
            noff[k] = 1
    nz = nc[2]
    cap = out.shape[0]
    m = 0
    for i in range(i0, i1):
        m0 = m
        c = cid[i]
        cz = c % nz
        cy = (c // nz) % nc[1]
        cx = c // (nz * nc[1])
        xi0, xi1, xi2 = x[i, 0], x[i, 1], x[i, 2]
        ri = rad[i]
        # the z cells of a column: one run [z0, z1] unless the stencil wraps around a periodic side
        if nz < 3:
            z0, z1, run = 0, nz - 1, True
        elif not per[2]:
            z0, z1, run = max(cz - 1, 0), min(cz + 1, nz - 1), True
        else:
            z0, z1, run = cz - 1, cz + 1, 1 <= cz <= nz - 2
        for a in range(noff[0]):
            gx = _cell(cx, offs[0, a], nc[0], per[0])
            if gx < 0:
                continue
            for b in range(noff[1]):
                gy = _cell(cy, offs[1, b], nc[1], per[1])
                if gy < 0:
                    continue
                col = (gx * nc[1] + gy) * nz
                for e in range(1 if run else noff[2]):
                    if run:
                        j0, j1 = start[col + z0], start[col + z1 + 1]
                    else:
                        g = col + _cell(cz, offs[2, e], nz, True)
                        j0, j1 = start[g], start[g + 1]
                    for j in range(max(j0, i + 1), j1):
                        dx = xi0 - x[j, 0]
                        dx = dx - Lx * (dx > hx) + Lx * (dx < -hx)
                        dy = xi1 - x[j, 1]
                        dy = dy - Ly * (dy > hy) + Ly * (dy < -hy)
                        dz = xi2 - x[j, 2]
                        dz = dz - Lz * (dz > hz) + Lz * (dz < -hz)
                        cut = ri + rad[j] + skin
                        if dx * dx + dy * dy + dz * dz < cut * cut:
                            if m < cap:
                                out[m] = j
                            m += 1
        cnt[i] = m - m0
        # sort the row (deterministic order for the history lookup): a row wrapping around a periodic side
        # is nearly sorted, the others are sorted already, so insertion sort is linear (a library sort on
        # 2 000 short rows cost a third of the whole build)
        if m <= cap:
            for q in range(m0 + 1, m):
                v = out[q]
                p = q - 1
                while p >= m0 and out[p] > v:
                    out[p + 1] = out[p]
                    p -= 1
                out[p + 1] = v
    return m


@njit(**FLAGS)
def transfer_history(old_first, old_nbr, old_touch, old_hist, old_roll, inv, first, nbr):
    """Carry each old pair's history to the new list if it touched at the last evaluation.

    ``inv[old_index] = new_index``.  A pair whose order flips (j < i in the
    new numbering) gets its history negated (it is the history of i relative
    to j).
    """
    m = nbr.shape[0]
    hist = np.zeros((m, 3))
    roll = np.zeros((m, 3))
    touch = np.zeros(m, np.bool_)
    n = first.shape[0] - 1
    for io in range(n):
        for k in range(old_first[io], old_first[io + 1]):
            if not old_touch[k]:
                continue
            a = inv[io]
            b = inv[old_nbr[k]]
            sign = 1.0
            if b < a:
                a, b = b, a
                sign = -1.0
            for q in range(first[a], first[a + 1]):
                if nbr[q] == b:
                    for c in range(3):
                        hist[q, c] = sign * old_hist[k, c]
                        roll[q, c] = sign * old_roll[k, c]
                    touch[q] = True
                    break
    return hist, roll, touch


# ------------------------------------------------------------ contact law
@njit(inline="always", **FAST)
def _contact(geo, vel, reff, meff, par, flags, dt, h, hr):
    """Force on i, torques on i and j, and the updated histories of one contact.

    ``(dx, dy, dz)`` points from j (or the wall contact point) to i, ``r``
    is its length; ``h*`` is the tangential spring, ``hr*`` the epsd2
    rolling torque.  Returns (Fx, Fy, Fz, Tix, Tiy, Tiz, Tjx, Tjy, Tjz,
    h0, h1, h2, hr0, hr1, hr2).  Arguments are packed in tuples (numba
    inlines functions of at most about 30 arguments): geo = (dx, dy, dz, r,
    radsum, ri, rj), vel = (v_rel, omega_i, omega_j), par = (E*, G*, cn, ct,
    mu, gamma, mu_r), flags = (tangential, cohesion, rolling, limitForce,
    tangential_reduce, wall, shear_update).
    """
    dx, dy, dz, r, radsum, ri, rj = geo
    vrx, vry, vrz, wix, wiy, wiz, wjx, wjy, wjz = vel
    Es, Gs, cn, ct, mu, gamma, mur = par
    tang, coh, roll, limit_force, tang_reduce, wall, shear_update = flags
    h0, h1, h2 = h
    hr0, hr1, hr2 = hr
    rinv = 1.0 / r
    enx, eny, enz = dx * rinv, dy * rinv, dz * rinv
    vn = vrx * enx + vry * eny + vrz * enz
    vtx, vty, vtz = vrx - vn * enx, vry - vn * eny, vrz - vn * enz
    deltan = radsum - r
    cri = ri - 0.5 * deltan
    crj = rj - 0.5 * deltan
    if wall:
        wrx, wry, wrz = cri * wix * rinv, cri * wiy * rinv, cri * wiz * rinv
    else:
        wrx = (cri * wix + crj * wjx) * rinv
        wry = (cri * wiy + crj * wjy) * rinv
        wrz = (cri * wiz + crj * wjz) * rinv
    vtr1 = vtx - (dz * wry - dy * wrz)
    vtr2 = vty - (dx * wrz - dz * wrx)
    vtr3 = vtz - (dy * wrx - dx * wry)
    # normal: Hertz + damping (normal_model_hertz.h)
    sq = math.sqrt(reff * deltan)
    kn = 4.0 / 3.0 * Es * sq
    kt = 8.0 * Gs * sq  # = S_t
    # gamma_n = -2 sqrt(5/6) beta sqrt(S_n m*) = cn sqrt(sq m*), cn = -2 sqrt(5/6) beta sqrt(2 E*)
    # (cn, ct per type pair from damping_coefficients): one root per contact for both dampers
    qsq = math.sqrt(sq * meff)
    gamman = cn * qsq
    gammat = ct * qsq
    Fn = kn * deltan - gamman * vn
    if limit_force and Fn < 0.0:
        Fn = 0.0
    Fcap = Fn
    Ftot = Fn
    # cohesion (cohesion_model_sjkr*.h): acts only while overlapping
    if coh != 0:
        if coh == 2:
            A = (2.0 * math.pi * ri * deltan) if wall else (4.0 * math.pi * reff * deltan)
        else:
            dd = deltan if coh == 1 else 2.0 * deltan
            if wall:
                dist = ri - dd
                A = math.pi * (ri * ri - dist * dist)
            else:
                rr = radsum - dd
                dl = ri - rj
                A = -math.pi / 4.0 * ((rr - radsum) * (rr + dl) * (rr - dl) * (rr + radsum)) / (rr * rr)
        Fc = -gamma * A
        Ftot += Fc
        if tang_reduce:
            Fcap += Fc
    Fx, Fy, Fz = Ftot * enx, Ftot * eny, Ftot * enz
    # tangential
    Ft1 = 0.0
    Ft2 = 0.0
    Ft3 = 0.0
    if tang == 1:
        if shear_update:
            h0 += vtr1 * dt
            h1 += vtr2 * dt
            h2 += vtr3 * dt
            rsht = h0 * enx + h1 * eny + h2 * enz
            h0 -= rsht * enx
            h1 -= rsht * eny
            h2 -= rsht * enz
        shrmag = math.sqrt(h0 * h0 + h1 * h1 + h2 * h2)
        Ft1, Ft2, Ft3 = -kt * h0, -kt * h1, -kt * h2
        Ft_shear = kt * shrmag
        Ft_fric = mu * abs(Fcap)
        if Ft_shear > Ft_fric:
            if shrmag != 0.0:
                ratio = Ft_fric / Ft_shear
                Ft1 *= ratio
                Ft2 *= ratio
                Ft3 *= ratio
                if shear_update:  # LIGGGHTS resets the spring only when it updates the history (not at setup)
                    h0, h1, h2 = -Ft1 / kt, -Ft2 / kt, -Ft3 / kt
            else:
                Ft1 = Ft2 = Ft3 = 0.0
        else:
            Ft1 -= gammat * vtr1
            Ft2 -= gammat * vtr2
            Ft3 -= gammat * vtr3
    else:
        Ft1, Ft2, Ft3 = -gammat * vtr1, -gammat * vtr2, -gammat * vtr3
        Ftm = math.sqrt(Ft1 * Ft1 + Ft2 * Ft2 + Ft3 * Ft3)
        Ffr = mu * abs(Fcap)
        if Ftm > Ffr:
            ratio = Ffr / Ftm
            Ft1 *= ratio
            Ft2 *= ratio
            Ft3 *= ratio
    Fx += Ft1
    Fy += Ft2
    Fz += Ft3
    tor1 = eny * Ft3 - enz * Ft2
    tor2 = enz * Ft1 - enx * Ft3
    tor3 = enx * Ft2 - eny * Ft1
    Tix, Tiy, Tiz = -cri * tor1, -cri * tor2, -cri * tor3
    Tjx, Tjy, Tjz = -crj * tor1, -crj * tor2, -crj * tor3
    # rolling
    if roll != 0:
        if wall:
            rwx, rwy, rwz = wrx, wry, wrz
            rref = ri
        else:
            rwx, rwy, rwz = wix - wjx, wiy - wjy, wiz - wjz
            rref = reff
        rtx = 0.0
        rty = 0.0
        rtz = 0.0
        if roll == 1:
            wm = math.sqrt(rwx * rwx + rwy * rwy + rwz * rwz)
            if wm > 0.0:
                if wall:
                    # LIGGGHTS 3.8.0: lever arm = particle radius for walls (found by crossval)
                    s = mur * kn * (ri - r) * ri / wm
                else:
                    s = mur * kn * deltan * rref / wm
                rtx, rty, rtz = rwx * s, rwy * s, rwz * s
                dot = rtx * enx + rty * eny + rtz * enz
                rtx -= enx * dot
                rty -= eny * dot
                rtz -= enz * dot
        else:
            dot = rwx * enx + rwy * eny + rwz * enz
            wtx, wty, wtz = rwx - enx * dot, rwy - eny * dot, rwz - enz * dot
            kr = kt * rref * rref
            rtx = hr0 + wtx * dt * kr
            rty = hr1 + wty * dt * kr
            rtz = hr2 + wtz * dt * kr
            rm = math.sqrt(rtx * rtx + rty * rty + rtz * rtz)
            rmax = abs(Fcap) * rref * mur
            if rm > rmax:
                f = rmax / rm
                rtx *= f
                rty *= f
                rtz *= f
            if shear_update:
                hr0, hr1, hr2 = rtx, rty, rtz
        Tix -= rtx
        Tiy -= rty
        Tiz -= rtz
        Tjx += rtx
        Tjy += rty
        Tjz += rtz
    return Fx, Fy, Fz, Tix, Tiy, Tiz, Tjx, Tjy, Tjz, h0, h1, h2, hr0, hr1, hr2


# ----------------------------------------------------------------- forces
@njit(**FAST)
def _pair_range(i0, i1, x, v, om, rad, mass, typ, first, nbr, pk, hist, roll_h, touch, L, per,
                Es, Gs, cn, ct, mu, gamma, mur, model, shear_update, dt, reset_on_sep, fo, to):
    """Contacts of the list entries of particles i0..i1-1, accumulated into fo, to (N, 3)."""
    tang, coh, rollm, limf, tred = model[0], model[1], model[2], model[3], model[4]
    for i in range(i0, i1):
        ti = int(typ[i])
        for k in range(first[i], first[i + 1]):
            j = nbr[k]
            dx = _min_image(x[i, 0] - x[j, 0], L[0], per[0])
            dy = _min_image(x[i, 1] - x[j, 1], L[1], per[1])
            dz = _min_image(x[i, 2] - x[j, 2], L[2], per[2])
            rsq = dx * dx + dy * dy + dz * dz
            radsum = rad[i] + rad[j]
            if rsq >= radsum * radsum:
                touch[k] = False
                if reset_on_sep:
                    for q in range(3):
                        hist[k, q] = 0.0
                        roll_h[k, q] = 0.0
                continue
            touch[k] = True
            tj = int(typ[j])
            reff = pk[k, 0]
            meff = pk[k, 1]
            (Fx, Fy, Fz, Tix, Tiy, Tiz, Tjx, Tjy, Tjz, hist[k, 0], hist[k, 1], hist[k, 2],
             roll_h[k, 0], roll_h[k, 1], roll_h[k, 2]) = _contact(
                (dx, dy, dz, math.sqrt(rsq), radsum, rad[i], rad[j]),
                (v[i, 0] - v[j, 0], v[i, 1] - v[j, 1], v[i, 2] - v[j, 2],
                 om[i, 0], om[i, 1], om[i, 2], om[j, 0], om[j, 1], om[j, 2]),
                reff, meff, (Es[ti, tj], Gs[ti, tj], cn[ti, tj], ct[ti, tj], mu[ti, tj], gamma[ti, tj], mur[ti, tj]),
                (tang, coh, rollm, limf, tred, False, shear_update), dt,
                (hist[k, 0], hist[k, 1], hist[k, 2]), (roll_h[k, 0], roll_h[k, 1], roll_h[k, 2]))
            fo[i, 0] += Fx
            fo[i, 1] += Fy
            fo[i, 2] += Fz
            fo[j, 0] -= Fx
            fo[j, 1] -= Fy
            fo[j, 2] -= Fz
            to[i, 0] += Tix
            to[i, 1] += Tiy
            to[i, 2] += Tiz
            to[j, 0] += Tjx
            to[j, 1] += Tjy
            to[j, 2] += Tjz


@njit(parallel=True, **FLAGS)
def pair_forces_parallel(x, v, om, rad, mass, typ, first, nbr, pk, hist, roll_h, touch, L, per,
                         Es, Gs, cn, ct, mu, gamma, mur, model, shear_update, dt, reset_on_sep, fbuf, tbuf):
    """Pair forces over chunks of particles, one force buffer per thread (race-free half list)."""
    n = x.shape[0]
    nthreads = fbuf.shape[0]
    fbuf[:] = 0.0
    tbuf[:] = 0.0
    nchunk = 8 * nthreads
    for c in prange(nchunk):
        t = nb.get_thread_id()
        _pair_range(c * n // nchunk, (c + 1) * n // nchunk, x, v, om, rad, mass, typ, first, nbr, pk, hist, roll_h,
                    touch, L, per, Es, Gs, cn, ct, mu, gamma, mur, model, shear_update, dt, reset_on_sep,
                    fbuf[t], tbuf[t])


@njit(**FLAGS)
def reduce_buffers(fbuf, tbuf, f, tq):
    n = f.shape[0]
    for i in range(n):
        for q in range(3):
            s = 0.0
            u = 0.0
            for t in range(fbuf.shape[0]):
                s += fbuf[t, i, q]
                u += tbuf[t, i, q]
            f[i, q] = s
            tq[i, q] = u


@njit(inline="always", **FLAGS)
def _wall_gap(x, i, w, wkind, wpt, wdir, wrad, wlen):
    """(dx, dy, dz, dist, ok): vector from the closest wall point to particle i, its length, and
    whether the particle faces the wall (within a cylinder's length)."""
    px = x[i, 0] - wpt[w, 0]
    py = x[i, 1] - wpt[w, 1]
    pz = x[i, 2] - wpt[w, 2]
    ax, ay, az = wdir[w, 0], wdir[w, 1], wdir[w, 2]
    s = px * ax + py * ay + pz * az
    if wkind[w] == 0:
        return s * ax, s * ay, s * az, abs(s), True
    if abs(s) > 0.5 * wlen[w]:
        return 0.0, 0.0, 0.0, 0.0, False
    qx, qy, qz = px - s * ax, py - s * ay, pz - s * az
    qn = math.sqrt(qx * qx + qy * qy + qz * qz)
    if qn == 0.0:
        return 0.0, 0.0, 0.0, 0.0, False
    g = (qn - wrad[w]) / qn  # outside the cylinder surface: from surface point to centre
    return qx * g, qy * g, qz * g, abs(qn - wrad[w]), True


@njit(**FLAGS)
def wall_neighbours(x, rad, skin, wkind, wpt, wdir, wrad, wlen, whist):
    """CSR list per wall of the particles within radius + skin of it; history of the others zeroed."""
    n = x.shape[0]
    nw = wkind.shape[0]
    first = np.zeros(nw + 1, np.int64)
    lst = np.empty(max(1, n * nw), np.int64)
    m = 0
    for w in range(nw):
        for i in range(n):
            dx, dy, dz, dist, ok = _wall_gap(x, i, w, wkind, wpt, wdir, wrad, wlen)
            if ok and dist < rad[i] + skin:
                lst[m] = i
                m += 1
            else:
                for q in range(whist.shape[2]):
                    whist[i, w, q] = 0.0
        first[w + 1] = m
    return first, lst[:m].copy()


@njit(**FLAGS)
def wall_forces(x, v, om, rad, mass, typ, wkind, wpt, wdir, wrad, wlen, wvel, wtyp, whist,
                Es, Gs, cn, ct, mu, gamma, mur, model, shear_update, dt, f, tq, wforce, wfirst, wlist):
    """Particle–wall contacts (planes, finite cylinders without end caps) of the listed particles."""
    nw = wkind.shape[0]
    tang, coh, rollm, limf, tred = model[0], model[1], model[2], model[3], model[4]
    for w in range(nw):
        for q in range(3):
            wforce[w, q] = 0.0
    for w in range(nw):
        for kk in range(wfirst[w], wfirst[w + 1]):
            i = wlist[kk]
            ti = int(typ[i])
            dx, dy, dz, dist, ok = _wall_gap(x, i, w, wkind, wpt, wdir, wrad, wlen)
            if not ok or dist >= rad[i] or dist == 0.0:
                for q in range(6):
                    whist[i, w, q] = 0.0
                continue
            tw = wtyp[w]
            (Fx, Fy, Fz, Tix, Tiy, Tiz, _a, _b, _c, whist[i, w, 0], whist[i, w, 1], whist[i, w, 2],
             _d, _e, _f) = _contact(
                (dx, dy, dz, dist, rad[i], rad[i], 0.0),
                (v[i, 0] - wvel[w, 0], v[i, 1] - wvel[w, 1], v[i, 2] - wvel[w, 2],
                 om[i, 0], om[i, 1], om[i, 2], 0.0, 0.0, 0.0),
                rad[i], mass[i], (Es[ti, tw], Gs[ti, tw], cn[ti, tw], ct[ti, tw], mu[ti, tw], gamma[ti, tw], mur[ti, tw]),
                (tang, coh, rollm, limf, tred, True, shear_update), dt,
                (whist[i, w, 0], whist[i, w, 1], whist[i, w, 2]), (whist[i, w, 3], whist[i, w, 4], whist[i, w, 5]))
            whist[i, w, 3], whist[i, w, 4], whist[i, w, 5] = _d, _e, _f
            f[i, 0] += Fx
            f[i, 1] += Fy
            f[i, 2] += Fz
            tq[i, 0] += Tix
            tq[i, 1] += Tiy
            tq[i, 2] += Tiz
            wforce[w, 0] -= Fx
            wforce[w, 1] -= Fy
            wforce[w, 2] -= Fz


# ------------------------------------------------------------ integration
@njit(**FLAGS)
def initial_integrate(x, v, om, f, tq, rad, mass, mode, pvel, x0, step0, step, dt):
    """nve/sphere first half (kick, drift, spin kick); fix move linear for prescribed particles (mode 1); mode 2:
    free without spin (nve: the spin is kept)."""
    dtf = 0.5 * dt
    for i in range(x.shape[0]):
        if mode[i] != 1:
            dtfm = dtf / mass[i]
            for q in range(3):
                v[i, q] += dtfm * f[i, q]
                x[i, q] += dt * v[i, q]
            dtir = dtf / 0.4 / (rad[i] * rad[i] * mass[i]) if mode[i] == 0 else 0.0
            for q in range(3):
                om[i, q] += dtir * tq[i, q]
        else:
            delta = (step - step0[i]) * dt
            for q in range(3):
                x[i, q] = x0[i, q] + pvel[i, q] * delta
                v[i, q] = pvel[i, q]


@njit(**FLAGS)
def final_integrate(v, om, f, tq, rad, mass, mode, dt):
    dtf = 0.5 * dt
    for i in range(v.shape[0]):
        if mode[i] != 1:
            dtfm = dtf / mass[i]
            dtir = dtf / 0.4 / (rad[i] * rad[i] * mass[i]) if mode[i] == 0 else 0.0
            for q in range(3):
                v[i, q] += dtfm * f[i, q]
                om[i, q] += dtir * tq[i, q]


@njit(**FLAGS)
def max_disp_sq(x, xhold, lo, hi, per):
    L = hi - lo
    m = 0.0
    for i in range(x.shape[0]):
        dx = _min_image(x[i, 0] - xhold[i, 0], L[0], per[0])
        dy = _min_image(x[i, 1] - xhold[i, 1], L[1], per[1])
        dz = _min_image(x[i, 2] - xhold[i, 2], L[2], per[2])
        d = dx * dx + dy * dy + dz * dz
        if d > m:
            m = d
    return m


# ------------------------------------------------------------- step loop
@njit(**FLAGS)
def _permute(a, order):
    b = np.empty_like(a)
    for k in range(order.shape[0]):
        b[k] = a[order[k]]
    return b


@njit(**FLAGS)
def pair_constants(first, nbr, rad, mass):
    """Effective radius and mass, and the squared touch distance (r_i + r_j)^2, of every list entry
    (computed once per rebuild)."""
    pk = np.empty((nbr.shape[0], 3))
    for i in range(first.shape[0] - 1):
        for k in range(first[i], first[i + 1]):
            j = nbr[k]
            pk[k, 0] = rad[i] * rad[j] / (rad[i] + rad[j])
            pk[k, 1] = mass[i] * mass[j] / (mass[i] + mass[j])
            radsum = rad[i] + rad[j]
            pk[k, 2] = radsum * radsum
    return pk


@njit(**FLAGS)
def rebuild(P, I, whist, first, nbr, hist, rollh, touch, lo, hi, per, skin, cell, W, wkind, threads):
    """Wrap, sort particles by cell, build the pair list, carry touching pairs' history.

    ``P`` holds the per-particle float arrays interleaved as (N, k, 3): x, v, om,
    f, tq, pvel, x0, xhold; ``I`` the per-particle scalars (k, N): rad, mass,
    typ, mode, step0, id.  Both are permuted in place.  The pair list is built
    on ``threads`` threads.  Returns the new list, history, the wall neighbour
    lists and -1, or the id of a particle outside the box.
    """
    x = P[:, 0]
    wrap_positions(x, lo, hi, per)
    bad = outside_box(x, lo, hi, per)
    if bad >= 0:
        return (first, nbr, np.zeros((0, 2)), hist, rollh, touch, np.zeros(1, np.int64), np.zeros(0, np.int64),
                I[5, bad])
    order, cid, start, nc = cell_order(x, lo, hi, cell)
    n = x.shape[0]
    inv = np.empty(n, np.int64)
    for k in range(n):
        inv[order[k]] = k
    P[:] = _permute(P, order)
    for k in range(I.shape[0]):
        I[k] = _permute(I[k], order)
    if whist.shape[1] > 0:
        whist[:] = _permute(whist, order)
    cid = _permute(cid, order)
    nf, nn = build_pairs(P[:, 0], I[0], lo, hi, per, skin, cid, start, nc, threads)
    h, r, t = transfer_history(first, nbr, touch, hist, rollh, inv, nf, nn)
    P[:, 7] = P[:, 0]
    wf, wl = wall_neighbours(P[:, 0], I[0], skin, wkind, W[0], W[1], W[2][:, 0], W[2][:, 1], whist)
    W[4] = W[0]  # wall positions at this build
    return nf, nn, pair_constants(nf, nn, I[0], I[1]), h, r, t, wf, wl, -1.0


@njit(**FLAGS)
def forces(P, I, first, nbr, pk, hist, rollh, touch, lo, hi, per, mats, model, reset_on_sep, gravity,
           W, wkind, wtyp, whist, wforce, wfirst, wlist, fbuf, tbuf, shear_update, dt):
    """All forces and torques on the particles (pairs, walls, body forces), in LIGGGHTS' order.

    ``gravity`` holds the body forces: (g_x, g_y, g_z) [m/s^2] and the viscous drag coefficient c [kg/s]
    (F = m g - c v, as LIGGGHTS' fix gravity and fix viscous, with the half-step velocity).
    """
    x, v, om, f, tq = P[:, 0], P[:, 1], P[:, 2], P[:, 3], P[:, 4]
    rad, mass = I[0], I[1]
    typ = I[2]
    L = hi - lo
    if fbuf.shape[0] == 1:
        f[:] = 0.0
        tq[:] = 0.0
        _pair_range(np.int64(0), x.shape[0], x, v, om, rad, mass, typ, first, nbr, pk, hist, rollh, touch, L, per,
                    mats[0], mats[1], mats[2], mats[3], mats[4], mats[5], mats[6], model, shear_update, dt, reset_on_sep,
                    f, tq)
    else:
        pair_forces_parallel(x, v, om, rad, mass, typ, first, nbr, pk, hist, rollh, touch, L, per,
                             mats[0], mats[1], mats[2], mats[3], mats[4], mats[5], mats[6], model, shear_update, dt,
                             reset_on_sep, fbuf, tbuf)
        reduce_buffers(fbuf, tbuf, f, tq)
    if wkind.shape[0] > 0:
        wall_forces(x, v, om, rad, mass, typ, wkind, W[0], W[1], W[2][:, 0], W[2][:, 1], W[3], wtyp, whist,
                    mats[0], mats[1], mats[2], mats[3], mats[4], mats[5], mats[6], model, shear_update, dt, f, tq, wforce,
                    wfirst, wlist)
    c = gravity[3]
    for i in range(x.shape[0]):
        for q in range(3):
            f[i, q] += mass[i] * gravity[q] - c * v[i, q]


@njit(**FLAGS)
def advance(nsteps, step, dt, P, I, first, nbr, pk, hist, rollh, touch, lo, hi, per, skin, cell, mats, model,
            reset_on_sep, gravity, W, wkind, wtyp, whist, wforce, wfirst, wlist, fbuf, tbuf):
    """Advance ``nsteps`` velocity-Verlet steps (as LIGGGHTS' Verlet + nve/sphere + fix move).

    Returns (step, first, nbr, pk, hist, rollh, touch, wfirst, wlist, rebuilds,
    lost_id) where lost_id is -1 unless a particle left a non-periodic box.
    A rebuild happens when a particle or a wall has moved more than half the
    skin since the last one (LAMMPS' check for particles).
    """
    nreb = 0
    for _ in range(nsteps):
        step += 1
        initial_integrate(P[:, 0], P[:, 1], P[:, 2], P[:, 3], P[:, 4], I[0], I[1], I[3], P[:, 5], P[:, 6], I[4], step, dt)
        for w in range(wkind.shape[0]):
            for q in range(3):
                W[0][w, q] += W[3][w, q] * dt
        wmove = 0.0
        for w in range(wkind.shape[0]):
            d2 = 0.0
            for q in range(3):
                d2 += (W[0][w, q] - W[4][w, q]) ** 2
            wmove = max(wmove, d2)
        if max(max_disp_sq(P[:, 0], P[:, 7], lo, hi, per), wmove) > 0.25 * skin * skin:
            first, nbr, pk, hist, rollh, touch, wfirst, wlist, lost = rebuild(
                P, I, whist, first, nbr, hist, rollh, touch, lo, hi, per, skin, cell, W, wkind, fbuf.shape[0])
            nreb += 1
            if lost >= 0:
                return step, first, nbr, pk, hist, rollh, touch, wfirst, wlist, nreb, lost
        forces(P, I, first, nbr, pk, hist, rollh, touch, lo, hi, per, mats, model, reset_on_sep, gravity,
               W, wkind, wtyp, whist, wforce, wfirst, wlist, fbuf, tbuf, np.bool_(True), dt)
        final_integrate(P[:, 1], P[:, 2], P[:, 3], P[:, 4], I[0], I[1], I[3], dt)
    return step, first, nbr, pk, hist, rollh, touch, wfirst, wlist, nreb, -1.0
