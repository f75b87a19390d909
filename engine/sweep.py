"""The block contact sweep: gather -> branch-free law on fixed-size blocks -> scatter, one sweep per step.

The same physics as :func:`engine.kernels._contact` (LIGGGHTS-PUBLIC 3.8.0,
see that module), restructured for speed:

* **gather**: the half-list rows of consecutive particles are tested for
  touch and the touching pairs compacted into a block without a branch (the
  whole contact record - offsets, relative velocity, spins, pair constants,
  radii, history - is always written, the fill count grows by the touch
  flag); a second pass gathers only what few scenes need (the epsd2 rolling
  history, the per-pair parameters with several types);
* **law**: one loop per part of the contact law (normal + damping,
  cohesion, tangential, forces and torques, rolling) over the block's
  structure-of-arrays fields; the model choices are branches outside these
  loops, so each model combination runs its own branch-free, vectorised
  loops (ymm square roots, divisions and FMAs);
* **scatter**: forces and torques added to both particles in list order
  (the order of the scalar loop), histories written back;
* **walls** (planes, cylinders) by the same route: a thread first gathers
  the wall contacts of its whole range into a wall block (the wall is a
  partner of zero radius and spin), runs the same law with the wall
  variants of cohesion and rolling, and scatters them;
* **one sweep per step**: with a half list (j > i) particle i's force is
  complete once its row is scattered, so its body forces, the second
  half-kick, the next step's kick and drift, the displacement check and the
  force zeroing follow in the same sweep;
* **threads** own contiguous particle ranges (balanced by list entries);
  a contribution to a particle of a later thread's range is deferred into
  the thread's own buffer; the particles that receive such contributions
  (marked at each rebuild) are finished in a second parallel region after
  the deferred contributions are added.  No N-sized buffer, no serial
  reduction.

The block is a flat per-thread array with field offsets that are
compile-time multiples of ``BLK``, so LLVM sees constant distances between
fields and vectorises the law loops without runtime alias checks.
"""

from __future__ import annotations

import math
import time

import numpy as np
from numba import njit, prange

from demwf_engine import bonds as BD
from demwf_engine import kernels as K
from demwf_engine.kernels import FAST, FLAGS, _wall_gap, periodic_lengths

#: contacts per block (the block of one thread stays in the L1/L2 cache)
BLK = 64
#: float fields of a block (offsets in units of BLK)
(DX, DY, DZ, RSQ, RADSUM, RI, RJ, REFF, MEFF, VRX, VRY, VRZ, WIX, WIY, WIZ, WJX, WJY, WJZ,
 H0, H1, H2, HR0, HR1, HR2, ES, GS, CN, CT, MU, GAM, MUR,
 ENX, ENY, ENZ, VT1, VT2, VT3, DELTAN, CRI, CRJ, KN, KT, GT, FN, FTOT, FCAP,
 FT1, FT2, FT3, FX, FY, FZ, TIX, TIY, TIZ, TJX, TJY, TJZ, COFF) = tuple(k * BLK for k in range(59))
NFIELD = 59
#: integer fields: i, j, list entry
II, JJ, KK = 0, BLK, 2 * BLK
# the gather's fill count is unsigned (an index Numba cannot prove non-negative costs a compare and a
# conditional move per access): unsigned offsets for the fields it writes
(U_DX, U_DY, U_DZ, U_RSQ, U_II, U_JJ, U_KK, U_BLK) = (np.uint64(v) for v in (DX, DY, DZ, RSQ, II, JJ, KK, BLK))
(U_VRX, U_VRY, U_VRZ, U_WIX, U_WIY, U_WIZ, U_WJX, U_WJY, U_WJZ, U_REFF, U_MEFF, U_RI, U_RJ, U_RADSUM, U_H0, U_H1,
 U_H2) = (np.uint64(v) for v in (VRX, VRY, VRZ, WIX, WIY, WIZ, WJX, WJY, WJZ, REFF, MEFF, RI, RJ, RADSUM, H0, H1, H2))
#: complete particles are finished in groups of at least this many (fewer calls, data still in cache)
FINISH = 256
#: padding (in float64) between per-thread slots of small shared arrays (one cache line = 8)
PAD = 8


def block_buffers(threads: int, nw: int):
    """Per-thread arrays: block floats (T, 2, NFIELD*BLK) and ints (T, 2, 3*BLK) (a pair block and a wall
    block), wall forces, largest displacement."""
    return (np.zeros((threads, 2, NFIELD * BLK)), np.zeros((threads, 2, 3 * BLK), np.uint32),
            np.zeros((threads, nw + PAD, 3)), np.zeros(threads * PAD))


# ------------------------------------------------------------------ law
@njit(**FAST)
def _gather2(nb_, b, bi, rollh, typ, mats, T, rolling_history):
    """Second gather of a compacted block: the rolling history (epsd2) and the per-pair parameters (several
    types); the rest of the record is written by the touch test."""
    if rolling_history:  # epsd2 only
        for m in range(nb_):
            k = bi[KK + m]
            b[HR0 + m] = rollh[k, 0]
            b[HR1 + m] = rollh[k, 1]
            b[HR2 + m] = rollh[k, 2]
    if T > 1:
        for m in range(nb_):
            ti = int(typ[bi[II + m]])
            tj = int(typ[bi[JJ + m]])
            b[ES + m] = mats[0, ti, tj]
            b[GS + m] = mats[1, ti, tj]
            b[CN + m] = mats[2, ti, tj]
            b[CT + m] = mats[3, ti, tj]
            b[MU + m] = mats[4, ti, tj]
            b[GAM + m] = mats[5, ti, tj]
            b[MUR + m] = mats[6, ti, tj]
            b[COFF + m] = mats[7, ti, tj]


@njit(**FAST)
def _fill_params(b, mats, t0):
    """Particles of one type t0 (walls may have others): the pair block's parameter fields hold the same value
    for every contact (filled once per sweep)."""
    for m in range(BLK):
        b[ES + m] = mats[0, t0, t0]
        b[GS + m] = mats[1, t0, t0]
        b[CN + m] = mats[2, t0, t0]
        b[CT + m] = mats[3, t0, t0]
        b[MU + m] = mats[4, t0, t0]
        b[GAM + m] = mats[5, t0, t0]
        b[MUR + m] = mats[6, t0, t0]
        b[COFF + m] = mats[7, t0, t0]


@njit(**FAST)
def _block_law(nb_, b, model, shear_update, dt, wall):
    """:func:`_law` with the history-update flag made a compile-time constant: the flag arrives at run time
    (one compilation of the sweep serves a run's setup evaluation and its steps), the law's loops are
    compiled for each value, branch-free."""
    if shear_update:
        _law(nb_, b, model, True, dt, wall)
    else:
        _law(nb_, b, model, False, dt, wall)


@njit(**FAST)
def _law(nb_, b, model, shear_update, dt, wall):
    """The contact law of :func:`engine.kernels._contact` over one block of pairs or (``wall``) of
    particle-wall contacts, part by part.

    A wall block holds the wall as a partner of zero radius and spin (RJ, WJ = 0) with RADSUM = REFF = the
    particle's radius: the normal and tangential parts are then the pair law's; cohesion and the rolling
    spin differ (LIGGGHTS' wall variants) and are branches outside the loops.
    """
    tang, coh, roll, limf, tred = model[0], model[1], model[2], model[3], model[4]
    # whole vectors only (the lanes past nb_ hold stale values and are never scattered)
    nb_ = (nb_ + 7) // 8 * 8
    # normal: geometry, Hertz, damping (normal_model_hertz.h)
    for m in range(nb_):
        r = math.sqrt(b[RSQ + m])
        rinv = 1.0 / r
        dx, dy, dz = b[DX + m], b[DY + m], b[DZ + m]
        enx, eny, enz = dx * rinv, dy * rinv, dz * rinv
        vrx, vry, vrz = b[VRX + m], b[VRY + m], b[VRZ + m]
        vn = vrx * enx + vry * eny + vrz * enz
        deltan = b[RADSUM + m] - r
        cri = b[RI + m] - 0.5 * deltan
        crj = b[RJ + m] - 0.5 * deltan
        wrx = (cri * b[WIX + m] + crj * b[WJX + m]) * rinv
        wry = (cri * b[WIY + m] + crj * b[WJY + m]) * rinv
        wrz = (cri * b[WIZ + m] + crj * b[WJZ + m]) * rinv
        b[VT1 + m] = (vrx - vn * enx) - (dz * wry - dy * wrz)
        b[VT2 + m] = (vry - vn * eny) - (dx * wrz - dz * wrx)
        b[VT3 + m] = (vrz - vn * enz) - (dy * wrx - dx * wry)
        sq = math.sqrt(b[REFF + m] * deltan)
        kn = 4.0 / 3.0 * b[ES + m] * sq
        qsq = math.sqrt(sq * b[MEFF + m])
        Fn = kn * deltan - b[CN + m] * qsq * vn
        if limf:
            Fn = max(Fn, 0.0)
        b[ENX + m], b[ENY + m], b[ENZ + m] = enx, eny, enz
        b[DELTAN + m], b[CRI + m], b[CRJ + m] = deltan, cri, crj
        b[KN + m] = kn
        b[KT + m] = 8.0 * b[GS + m] * sq
        b[GT + m] = b[CT + m] * qsq
        b[FN + m] = Fn
    # cohesion (cohesion_model_sjkr*.h)
    if coh == 0:
        for m in range(nb_):
            b[FTOT + m] = b[FN + m]
            b[FCAP + m] = b[FN + m]
    elif coh == 2:
        for m in range(nb_):
            if wall:  # (a loop-invariant branch: LLVM unswitches it)
                A = 2.0 * math.pi * b[RI + m] * b[DELTAN + m]
            else:
                A = 4.0 * math.pi * b[REFF + m] * b[DELTAN + m]
            Fc = -b[GAM + m] * A
            b[FTOT + m] = b[FN + m] + Fc
            b[FCAP + m] = b[FN + m] + Fc if tred else b[FN + m]
    elif coh == 4:
        # sjkr2 between the cohesion spheres (a cohesion radius): their overlap, with COFF = 1 - lambda; GAM holds
        # gamma lambda (demwf.physics.analytic.PairLaw).  A branch of its own, so that the plain sjkr2 loop above
        # stays the code it was
        for m in range(nb_):
            dc = max(b[DELTAN + m] - b[COFF + m] * b[RADSUM + m], 0.0)
            if wall:
                A = 2.0 * math.pi * b[RI + m] * dc
            else:
                A = 4.0 * math.pi * b[REFF + m] * dc
            Fc = -b[GAM + m] * A
            b[FTOT + m] = b[FN + m] + Fc
            b[FCAP + m] = b[FN + m] + Fc if tred else b[FN + m]
    elif wall:
        scale = 1.0 if coh == 1 else 2.0
        for m in range(nb_):
            ri = b[RI + m]
            dist = ri - scale * b[DELTAN + m]
            Fc = -b[GAM + m] * (math.pi * (ri * ri - dist * dist))
            b[FTOT + m] = b[FN + m] + Fc
            b[FCAP + m] = b[FN + m] + Fc if tred else b[FN + m]
    else:
        scale = 1.0 if coh == 1 else 2.0
        for m in range(nb_):
            radsum = b[RADSUM + m]
            rr = radsum - scale * b[DELTAN + m]
            dl = b[RI + m] - b[RJ + m]
            A = -math.pi / 4.0 * ((rr - radsum) * (rr + dl) * (rr - dl) * (rr + radsum)) / (rr * rr)
            Fc = -b[GAM + m] * A
            b[FTOT + m] = b[FN + m] + Fc
            b[FCAP + m] = b[FN + m] + Fc if tred else b[FN + m]
    # tangential (tangential_model_history.h / _no_history.h)
    if tang == 1:
        for m in range(nb_):
            h0, h1, h2 = b[H0 + m], b[H1 + m], b[H2 + m]
            enx, eny, enz = b[ENX + m], b[ENY + m], b[ENZ + m]
            if shear_update:
                h0 += b[VT1 + m] * dt
                h1 += b[VT2 + m] * dt
                h2 += b[VT3 + m] * dt
                rsht = h0 * enx + h1 * eny + h2 * enz
                h0 -= rsht * enx
                h1 -= rsht * eny
                h2 -= rsht * enz
            kt = b[KT + m]
            gt = b[GT + m]
            shrmag = math.sqrt(h0 * h0 + h1 * h1 + h2 * h2)
            Ft_shear = kt * shrmag
            Ft_fric = b[MU + m] * abs(b[FCAP + m])
            slide = Ft_shear > Ft_fric
            # slide implies shrmag > 0 (Ft_fric >= 0); the scalar law's shrmag == 0 branch is unreachable
            ratio = Ft_fric / Ft_shear if slide else 1.0
            g = 0.0 if slide else gt
            Ft1 = -kt * h0 * ratio - g * b[VT1 + m]
            Ft2 = -kt * h1 * ratio - g * b[VT2 + m]
            Ft3 = -kt * h2 * ratio - g * b[VT3 + m]
            if shear_update:
                b[H0 + m] = -Ft1 / kt if slide else h0
                b[H1 + m] = -Ft2 / kt if slide else h1
                b[H2 + m] = -Ft3 / kt if slide else h2
            b[FT1 + m], b[FT2 + m], b[FT3 + m] = Ft1, Ft2, Ft3
    else:
        for m in range(nb_):
            gt = b[GT + m]
            Ft1, Ft2, Ft3 = -gt * b[VT1 + m], -gt * b[VT2 + m], -gt * b[VT3 + m]
            Ftm = math.sqrt(Ft1 * Ft1 + Ft2 * Ft2 + Ft3 * Ft3)
            Ffr = b[MU + m] * abs(b[FCAP + m])
            ratio = Ffr / Ftm if Ftm > Ffr else 1.0
            b[FT1 + m], b[FT2 + m], b[FT3 + m] = Ft1 * ratio, Ft2 * ratio, Ft3 * ratio
    # forces and torques
    for m in range(nb_):
        enx, eny, enz = b[ENX + m], b[ENY + m], b[ENZ + m]
        Ft1, Ft2, Ft3 = b[FT1 + m], b[FT2 + m], b[FT3 + m]
        Ftot = b[FTOT + m]
        b[FX + m] = Ftot * enx + Ft1
        b[FY + m] = Ftot * eny + Ft2
        b[FZ + m] = Ftot * enz + Ft3
        tor1 = eny * Ft3 - enz * Ft2
        tor2 = enz * Ft1 - enx * Ft3
        tor3 = enx * Ft2 - eny * Ft1
        cri, crj = b[CRI + m], b[CRJ + m]
        b[TIX + m], b[TIY + m], b[TIZ + m] = -cri * tor1, -cri * tor2, -cri * tor3
        b[TJX + m], b[TJY + m], b[TJZ + m] = -crj * tor1, -crj * tor2, -crj * tor3
    # rolling (rolling_model_cdt.h / rolling_model_epsd2.h); against a wall the relative spin is the
    # particle's, scaled by its contact radius (engine.kernels._contact): kept in the spin fields of j
    if roll != 0 and wall:
        for m in range(nb_):
            rinv = 1.0 / math.sqrt(b[RSQ + m])
            cri = b[CRI + m]
            b[WJX + m] = -(cri * b[WIX + m]) * rinv
            b[WJY + m] = -(cri * b[WIY + m]) * rinv
            b[WJZ + m] = -(cri * b[WIZ + m]) * rinv
            b[WIX + m] = 0.0
            b[WIY + m] = 0.0
            b[WIZ + m] = 0.0
    if roll == 1:
        for m in range(nb_):
            rwx, rwy, rwz = b[WIX + m] - b[WJX + m], b[WIY + m] - b[WJY + m], b[WIZ + m] - b[WJZ + m]
            enx, eny, enz = b[ENX + m], b[ENY + m], b[ENZ + m]
            wm = math.sqrt(rwx * rwx + rwy * rwy + rwz * rwz)
            s = b[MUR + m] * b[KN + m] * b[DELTAN + m] * b[REFF + m] / wm if wm > 0.0 else 0.0
            rtx, rty, rtz = rwx * s, rwy * s, rwz * s
            dot = rtx * enx + rty * eny + rtz * enz
            # the rolling torque goes into the (no longer needed) relative-velocity fields
            b[VT1 + m], b[VT2 + m], b[VT3 + m] = rtx - enx * dot, rty - eny * dot, rtz - enz * dot
    elif roll == 2:
        for m in range(nb_):
            rwx, rwy, rwz = b[WIX + m] - b[WJX + m], b[WIY + m] - b[WJY + m], b[WIZ + m] - b[WJZ + m]
            enx, eny, enz = b[ENX + m], b[ENY + m], b[ENZ + m]
            rref = b[REFF + m]
            dot = rwx * enx + rwy * eny + rwz * enz
            kr = b[KT + m] * rref * rref
            rtx = b[HR0 + m] + (rwx - enx * dot) * dt * kr
            rty = b[HR1 + m] + (rwy - eny * dot) * dt * kr
            rtz = b[HR2 + m] + (rwz - enz * dot) * dt * kr
            rm = math.sqrt(rtx * rtx + rty * rty + rtz * rtz)
            rmax = abs(b[FCAP + m]) * rref * b[MUR + m]
            f = rmax / rm if rm > rmax else 1.0
            rtx *= f
            rty *= f
            rtz *= f
            if shear_update:
                b[HR0 + m], b[HR1 + m], b[HR2 + m] = rtx, rty, rtz
            b[VT1 + m], b[VT2 + m], b[VT3 + m] = rtx, rty, rtz
    if roll != 0:
        for m in range(nb_):
            rtx, rty, rtz = b[VT1 + m], b[VT2 + m], b[VT3 + m]
            b[TIX + m] -= rtx
            b[TIY + m] -= rty
            b[TIZ + m] -= rtz
            b[TJX + m] += rtx
            b[TJY + m] += rty
            b[TJZ + m] += rtz


@njit(**FAST)
def _scatter(nb_, b, bi, P, hist, rollh, model, own_end, dj, dv, nd):
    """Add a block's forces and torques in list order; contributions to j >= own_end are deferred.

    Returns the new fill count of the deferred buffer (``dj`` particle rows,
    ``dv`` (., 6) force and torque).
    """
    for m in range(nb_):
        i = bi[II + m]
        j = bi[JJ + m]
        Fx, Fy, Fz = b[FX + m], b[FY + m], b[FZ + m]
        P[i, 3, 0] += Fx
        P[i, 3, 1] += Fy
        P[i, 3, 2] += Fz
        P[i, 4, 0] += b[TIX + m]
        P[i, 4, 1] += b[TIY + m]
        P[i, 4, 2] += b[TIZ + m]
        if j < own_end:
            P[j, 3, 0] -= Fx
            P[j, 3, 1] -= Fy
            P[j, 3, 2] -= Fz
            P[j, 4, 0] += b[TJX + m]
            P[j, 4, 1] += b[TJY + m]
            P[j, 4, 2] += b[TJZ + m]
        else:
            dj[nd] = j
            dv[nd, 0], dv[nd, 1], dv[nd, 2] = -Fx, -Fy, -Fz
            dv[nd, 3], dv[nd, 4], dv[nd, 5] = b[TJX + m], b[TJY + m], b[TJZ + m]
            nd += 1
    if model[0] == 1:
        for m in range(nb_):
            k = bi[KK + m]
            hist[k, 0], hist[k, 1], hist[k, 2] = b[H0 + m], b[H1 + m], b[H2 + m]
    if model[2] == 2:
        for m in range(nb_):
            k = bi[KK + m]
            rollh[k, 0], rollh[k, 1], rollh[k, 2] = b[HR0 + m], b[HR1 + m], b[HR2 + m]
    return nd


@njit(**FAST)
def _flush(nb_, b, bi, P, hist, rollh, typ, mats, T, model, shear_update, dt, own_end, dj, dv, nd, upto):
    """Second gather, law and scatter of a compacted block (``upto`` < 6 stops early: :func:`profile`)."""
    if upto >= 2:
        _gather2(nb_, b, bi, rollh, typ, mats, T, model[2] == 2)
    if upto >= 3:
        _block_law(nb_, b, model, shear_update, dt, False)
    if upto >= 4:
        nd = _scatter(nb_, b, bi, P, hist, rollh, model, own_end, dj, dv, nd)
    return nd


# --------------------------------------------------------------- finish
@njit(**FAST)
def _wall_scatter(nb_, b, bi, P, whist, wforce, model):
    """Add a wall block's forces and torques to its particles (in gather order) and wall totals, histories
    written back.  (The first loop repeats :func:`_scatter`'s additions to i on purpose: a helper shared by
    both would take arrays and pay reference counting per call in the hot loop.)"""
    for m in range(nb_):
        i = bi[II + m]
        w = bi[JJ + m]
        Fx, Fy, Fz = b[FX + m], b[FY + m], b[FZ + m]
        P[i, 3, 0] += Fx
        P[i, 3, 1] += Fy
        P[i, 3, 2] += Fz
        P[i, 4, 0] += b[TIX + m]
        P[i, 4, 1] += b[TIY + m]
        P[i, 4, 2] += b[TIZ + m]
        wforce[w, 0] -= Fx
        wforce[w, 1] -= Fy
        wforce[w, 2] -= Fz
    if model[0] == 1:
        for m in range(nb_):
            i, w = bi[II + m], bi[JJ + m]
            whist[i, w, 0], whist[i, w, 1], whist[i, w, 2] = b[H0 + m], b[H1 + m], b[H2 + m]
    if model[2] == 2:
        for m in range(nb_):
            i, w = bi[II + m], bi[JJ + m]
            whist[i, w, 3], whist[i, w, 4], whist[i, w, 5] = b[HR0 + m], b[HR1 + m], b[HR2 + m]


@njit(**FAST)
def _walls(a, b_, P, I, pwf, pwl, W, wkind, wtyp, whist, wforce, mats, model, shear_update, dt, b, bi):
    """Wall contacts of the particles a..b_-1, gathered into the wall block (a wall is a partner of zero
    radius and spin), the block law, scattered in gather order (each particle's walls in list order).

    They depend only on the particle's own state, so a thread does all of its range's walls before its
    pair rows, in full blocks (a wall block per group of finished particles held 10-15 contacts and
    cost more than the scalar law it replaced).
    """
    x = P[:, 0]
    rad, mass, typ = I[0], I[1], I[2]
    wpt, wdir, wrad, wlen, wvel = W[0], W[1], W[2][:, 0], W[2][:, 1], W[3]
    m = np.int64(0)
    for q in range(pwf[a], pwf[b_]):  # the entries of the particles a..b_-1 (in particle order)
        w = pwl[0, q]
        i = pwl[1, q]
        ri = rad[i]
        dx, dy, dz, dist, ok = _wall_gap(x, i, w, wkind, wpt, wdir, wrad, wlen)
        if not ok or dist >= ri or dist == 0.0:
            for s in range(6):
                whist[i, w, s] = 0.0
            continue
        ti = int(typ[i])
        tw = wtyp[w]
        b[DX + m], b[DY + m], b[DZ + m], b[RSQ + m] = dx, dy, dz, dist * dist  # sqrt(dist^2) == dist
        b[VRX + m] = P[i, 1, 0] - wvel[w, 0]
        b[VRY + m] = P[i, 1, 1] - wvel[w, 1]
        b[VRZ + m] = P[i, 1, 2] - wvel[w, 2]
        b[WIX + m], b[WIY + m], b[WIZ + m] = P[i, 2, 0], P[i, 2, 1], P[i, 2, 2]
        b[WJX + m], b[WJY + m], b[WJZ + m] = 0.0, 0.0, 0.0
        b[RI + m], b[RJ + m], b[RADSUM + m], b[REFF + m], b[MEFF + m] = ri, 0.0, ri, ri, mass[i]
        b[H0 + m], b[H1 + m], b[H2 + m] = whist[i, w, 0], whist[i, w, 1], whist[i, w, 2]
        b[HR0 + m], b[HR1 + m], b[HR2 + m] = whist[i, w, 3], whist[i, w, 4], whist[i, w, 5]
        b[ES + m], b[GS + m], b[CN + m], b[CT + m] = mats[0, ti, tw], mats[1, ti, tw], mats[2, ti, tw], mats[3, ti, tw]
        b[MU + m], b[GAM + m], b[MUR + m] = mats[4, ti, tw], mats[5, ti, tw], mats[6, ti, tw]
        b[COFF + m] = mats[7, ti, tw]
        bi[II + m], bi[JJ + m] = i, w
        m += 1
        if m == BLK:
            _block_law(m, b, model, shear_update, dt, True)
            _wall_scatter(m, b, bi, P, whist, wforce, model)
            m = np.int64(0)
    if m > 0:
        _block_law(m, b, model, shear_update, dt, True)
        _wall_scatter(m, b, bi, P, whist, wforce, model)


@njit(**FAST)
def _finish(a, b_, ext, want_ext, P, I, mode, step, gravity, dt, dmax, t, upto):
    """Body forces and integration of the particles a..b_-1 whose ``ext`` flag equals ``want_ext`` (their
    pair and wall forces are complete).

    ``upto`` below 5 skips it (:func:`profile`).
    ``mode`` 0: forces only (a run's setup); 1: forces and the second
    half-kick (the last step of a call); 2: also the next step's kick and
    drift (step ``step``), the displacement since the last rebuild (largest
    square into ``dmax[t*PAD]``) and the force zeroing.
    """
    if upto < 5:
        return
    rad, mass, pmode, step0 = I[0], I[1], I[3], I[4]
    gx, gy, gz, c = gravity[0], gravity[1], gravity[2], gravity[3]
    dtf = 0.5 * dt
    d2max = dmax[t * PAD]
    for i in range(a, b_):
        if ext[i] != want_ext:
            continue
        mi = mass[i]
        P[i, 3, 0] += mi * gx - c * P[i, 1, 0]
        P[i, 3, 1] += mi * gy - c * P[i, 1, 1]
        P[i, 3, 2] += mi * gz - c * P[i, 1, 2]
        if mode == 0:
            continue
        free = pmode[i] != 1
        dtfm = dtf / mi
        dtir = dtf / 0.4 / (rad[i] * rad[i] * mi) if pmode[i] == 0 else 0.0
        if free:
            for q in range(3):
                P[i, 1, q] += dtfm * P[i, 3, q]
                P[i, 2, q] += dtir * P[i, 4, q]
        if mode == 1:
            continue
        if free:
            for q in range(3):
                P[i, 1, q] += dtfm * P[i, 3, q]
                P[i, 0, q] += dt * P[i, 1, q]
                P[i, 2, q] += dtir * P[i, 4, q]
        else:
            delta = (step - step0[i]) * dt
            for q in range(3):
                P[i, 0, q] = P[i, 6, q] + P[i, 5, q] * delta
                P[i, 1, q] = P[i, 5, q]
        d2 = 0.0
        for q in range(3):
            P[i, 3, q] = 0.0
            P[i, 4, q] = 0.0
            d = P[i, 0, q] - P[i, 7, q]
            d2 += d * d
        d2max = max(d2max, d2)
    dmax[t * PAD] = d2max


# ---------------------------------------------------------------- sweep
@njit(**FAST)
def _sweep_range(t, r0, r1, P, I, first, nbr, pk, hist, rollh, touch, Lp, hL, mats, model, reset_on_sep,
                 gravity, W, wkind, wtyp, whist, pwf, pwl, ext, ptype, bfl, bin_, wforce, dmax, dj, dv,
                 shear_update, dt, mode, step, upto):
    """Rows r0..r1-1 of thread t: their walls, then gather, law, scatter block by block, finishing the
    complete particles on the way.

    Returns the number of deferred contributions.
    """
    rad, typ = I[0], I[2]
    b, bw = bfl[t, 0], bfl[t, 1]
    bi, biw = bin_[t, 0], bin_[t, 1]
    wf = wforce[t]
    # the pairs' parameters: filled once when the particles have one type (walls may have others), else gathered
    # pair by pair
    T = 1 if ptype[0] >= 0 else mats.shape[1]
    if T == 1:
        _fill_params(b, mats, ptype[0])
    if upto >= 6 and pwf[r1] > pwf[r0]:
        _walls(r0, r1, P, I, pwf, pwl, W, wkind, wtyp, whist, wf, mats, model, shear_update, dt, bw, biw)
    Lx, Ly, Lz = Lp[0], Lp[1], Lp[2]
    hx, hy, hz = hL[0], hL[1], hL[2]
    m = np.uint64(0)
    nd = np.int64(0)
    done = r0
    for i in range(r0, r1):
        k0 = first[i]
        k1 = first[i + 1]
        if m + (k1 - k0) > U_BLK and m > 0:  # the row may not fit: flush, then particles before i are complete
            nd = _flush(np.int64(m), b, bi, P, hist, rollh, typ, mats, T, model, shear_update, dt, r1, dj,
                       dv, nd, upto)
            m = np.uint64(0)
            if i - done >= FINISH:
                _finish(done, i, ext, np.bool_(False), P, I, mode, step, gravity, dt, dmax, t, upto)
                done = i
        xi0, xi1, xi2 = P[i, 0, 0], P[i, 0, 1], P[i, 0, 2]
        vi0, vi1, vi2 = P[i, 1, 0], P[i, 1, 1], P[i, 1, 2]
        wi0, wi1, wi2 = P[i, 2, 0], P[i, 2, 1], P[i, 2, 2]
        ri = rad[i]
        for k in range(k0, k1):
            j = nbr[k]
            dx = xi0 - P[j, 0, 0]
            dx = dx - Lx * (dx > hx) + Lx * (dx < -hx)
            dy = xi1 - P[j, 0, 1]
            dy = dy - Ly * (dy > hy) + Ly * (dy < -hy)
            dz = xi2 - P[j, 0, 2]
            dz = dz - Lz * (dz > hz) + Lz * (dz < -hz)
            rsq = dx * dx + dy * dy + dz * dz
            hit = rsq < pk[k, 2]  # (r_i + r_j)^2, sequential in k: no radius load per entry
            touch[k] = hit
            # branch-free compaction: the whole contact record always written, kept only if it touches
            b[U_DX + m] = dx
            b[U_DY + m] = dy
            b[U_DZ + m] = dz
            b[U_RSQ + m] = rsq
            b[U_VRX + m] = vi0 - P[j, 1, 0]
            b[U_VRY + m] = vi1 - P[j, 1, 1]
            b[U_VRZ + m] = vi2 - P[j, 1, 2]
            b[U_WIX + m] = wi0
            b[U_WIY + m] = wi1
            b[U_WIZ + m] = wi2
            b[U_WJX + m] = P[j, 2, 0]
            b[U_WJY + m] = P[j, 2, 1]
            b[U_WJZ + m] = P[j, 2, 2]
            b[U_REFF + m] = pk[k, 0]
            b[U_MEFF + m] = pk[k, 1]
            rj = rad[j]
            b[U_RI + m] = ri
            b[U_RJ + m] = rj
            b[U_RADSUM + m] = ri + rj
            b[U_H0 + m] = hist[k, 0]
            b[U_H1 + m] = hist[k, 1]
            b[U_H2 + m] = hist[k, 2]
            bi[U_II + m] = i
            bi[U_JJ + m] = j
            bi[U_KK + m] = k
            m += np.uint64(hit)
            if m == U_BLK:  # a row longer than the block (rare): flush mid-row, particle i not yet complete
                nd = _flush(np.int64(m), b, bi, P, hist, rollh, typ, mats, T, model, shear_update, dt, r1, dj,
                           dv, nd, upto)
                m = np.uint64(0)
            if reset_on_sep and not hit:
                for q in range(3):
                    hist[k, q] = 0.0
                    rollh[k, q] = 0.0
    if m > 0:
        nd = _flush(np.int64(m), b, bi, P, hist, rollh, typ, mats, T, model, shear_update, dt, r1, dj,
                   dv, nd, upto)
    _finish(done, r1, ext, np.bool_(False), P, I, mode, step, gravity, dt, dmax, t, upto)
    return nd


@njit(**FAST)
def _finish_ext(t, ranges, P, I, gravity, dt, mode, step, dmax, ext, dj, dv, ndef, upto):
    """Second region of thread t: add the deferred contributions to its particles, then finish them."""
    r0, r1 = ranges[t], ranges[t + 1]
    for s in range(t):
        for q in range(ndef[s * PAD]):
            j = dj[s, q]
            if r0 <= j < r1:
                P[j, 3, 0] += dv[s, q, 0]
                P[j, 3, 1] += dv[s, q, 1]
                P[j, 3, 2] += dv[s, q, 2]
                P[j, 4, 0] += dv[s, q, 3]
                P[j, 4, 1] += dv[s, q, 4]
                P[j, 4, 2] += dv[s, q, 5]
    _finish(r0, r1, ext, np.bool_(True), P, I, mode, step, gravity, dt, dmax, t, upto)


@njit(parallel=True, **FLAGS)
def _sweep_threads(ranges, P, I, first, nbr, pk, hist, rollh, touch, Lp, hL, mats, model, reset_on_sep, gravity,
                   W, wkind, wtyp, whist, pwf, pwl, ext, ptype, bfl, bin_, wforce, dmax, dj, dv, ndef, shear_update, dt,
                   mode, step, upto):
    nt = ranges.shape[0] - 1
    for t in prange(nt):
        ndef[t * PAD] = _sweep_range(np.int64(t), ranges[t], ranges[t + 1], P, I, first, nbr, pk, hist, rollh, touch,
                                     Lp, hL, mats, model, reset_on_sep, gravity, W, wkind, wtyp, whist, pwf, pwl, ext,
                                     ptype, bfl, bin_, wforce, dmax, dj[t], dv[t], shear_update, dt, mode, step, upto)
    for t in prange(nt):
        _finish_ext(np.int64(t), ranges, P, I, gravity, dt, mode, step, dmax, ext, dj, dv, ndef, upto)


@njit(**FLAGS)
def sweep(S, P, I, first, nbr, pk, hist, rollh, touch, Lp, hL, mats, model, reset_on_sep, gravity,
          W, wkind, wtyp, whist, wforce, shear_update, dt, mode, step, upto=6):
    """One force evaluation (and, with ``mode``, integration: see :func:`_finish`); total wall forces into
    ``wforce``; returns the largest squared displacement since the last rebuild (mode 2).

    ``S`` is the sweep state of :func:`partition`: (ranges, ext, pwf, pwl,
    dj, dv, ndef, bfl, bin_, wf_threads, dmax, and the list's nbr and first
    as unsigned integers: unsigned indices need no negative-index check).
    """
    ranges, ext, pwf, pwl, dj, dv, ndef, bfl, bin_, wft, dmax, nbr, first, ptype = S
    nt = ranges.shape[0] - 1
    wft[:] = 0.0
    for t in range(nt):
        dmax[t * PAD] = 0.0
    if nt == 1:
        _sweep_range(np.int64(0), ranges[0], ranges[1], P, I, first, nbr, pk, hist, rollh, touch, Lp, hL, mats, model,
                     reset_on_sep, gravity, W, wkind, wtyp, whist, pwf, pwl, ext, ptype, bfl, bin_, wft, dmax, dj[0],
                     dv[0], shear_update, dt, mode, step, upto)
    else:
        _sweep_threads(ranges, P, I, first, nbr, pk, hist, rollh, touch, Lp, hL, mats, model, reset_on_sep, gravity,
                       W, wkind, wtyp, whist, pwf, pwl, ext, ptype, bfl, bin_, wft, dmax, dj, dv, ndef, shear_update,
                       dt, mode, step, upto)
    nw = wforce.shape[0]
    wforce[:] = 0.0
    d2 = 0.0
    for t in range(nt):
        wforce += wft[t, :nw]
        d2 = max(d2, dmax[t * PAD])
    return d2


# ------------------------------------------------------------ partition
@njit(**FLAGS)
def partition(first, nbr, wfirst, wlist, n, nw, threads, bfl, bin_, wft, dmax, typ):
    """Thread ranges balanced by list entries, the particles with contributions from another thread's rows,
    per-particle wall lists and deferred buffers (after every rebuild); and the particles' common type index
    (``typ`` the 0-based type of each row), or -1 when they have several."""
    nt = max(1, min(threads, n // 64)) if n > 0 else 1
    ranges = np.zeros(nt + 1, np.int64)
    m = first[n]
    t = 1
    for i in range(n):
        while t < nt and first[i] >= t * m // nt:
            ranges[t] = i
            t += 1
    while t < nt:
        ranges[t] = n
        t += 1
    ranges[nt] = n
    ext = np.zeros(n, np.bool_)
    cnt = np.zeros(nt, np.int64)
    for t in range(nt):
        for i in range(ranges[t], ranges[t + 1]):
            for k in range(first[i], first[i + 1]):
                if nbr[k] >= ranges[t + 1]:
                    ext[nbr[k]] = True
                    cnt[t] += 1
    cap = max(1, cnt.max())
    dj = np.zeros((nt, cap), np.int64)
    dv = np.zeros((nt, cap, 6))
    ndef = np.zeros(nt * PAD, np.int64)
    # per-particle wall lists (CSR by particle: (wall, particle) per entry) from the per-wall lists
    pwf = np.zeros(n + 1, np.int64)
    for w in range(nw):
        for q in range(wfirst[w], wfirst[w + 1]):
            pwf[wlist[q] + 1] += 1
    for i in range(n):
        pwf[i + 1] += pwf[i]
    fill = pwf[:-1].copy()
    pwl = np.zeros((2, max(1, pwf[n])), np.int64)  # (wall, particle) per entry
    for w in range(nw):
        for q in range(wfirst[w], wfirst[w + 1]):
            i = wlist[q]
            pwl[0, fill[i]] = w
            pwl[1, fill[i]] = i
            fill[i] += 1
    ptype = np.full(1, int(typ[0]) if n > 0 else 0, np.int64)
    for i in range(n):
        if int(typ[i]) != ptype[0]:
            ptype[0] = -1
            break
    return (ranges, ext, pwf, pwl, dj, dv, ndef, bfl, bin_, wft, dmax, nbr.astype(np.uint32), first.astype(np.uint64),
            ptype)


# ------------------------------------------------------------ step loop
@njit(**FLAGS)
def _move_walls(W, dt):
    """Move the walls one step; return the largest squared travel since the last rebuild."""
    d2 = 0.0
    for w in range(W.shape[1]):
        s = 0.0
        for q in range(3):
            W[0][w, q] += W[3][w, q] * dt
            s += (W[0][w, q] - W[4][w, q]) ** 2
        d2 = max(d2, s)
    return d2


@njit(**FLAGS)
def rebuild(P, I, whist, L, box, Wt, threads, S, Bd):
    """Neighbour rebuild (:func:`engine.kernels.rebuild`), the bonds' rows (:func:`engine.bonds.update_rows`)
    and the new thread partition; lost id or -1."""
    first, nbr, pk, hist, rollh, touch = L
    lo, hi, per, skin, cell = box
    W, wkind, wtyp = Wt
    first, nbr, pk, hist, rollh, touch, wfirst, wlist, lost = K.rebuild(
        P, I, whist, first, nbr, hist, rollh, touch, lo, hi, per, skin, cell, W, wkind, threads)
    if lost >= 0:
        return (first, nbr, pk, hist, rollh, touch), S, lost
    BD.update_rows(I, Bd, first, nbr, pk)
    S = partition(first, nbr, wfirst, wlist, P.shape[0], W.shape[1], threads, S[7], S[8], S[9], S[10], I[2])
    return (first, nbr, pk, hist, rollh, touch), S, -1.0


@njit(**FLAGS)
def setup_forces(P, I, L, S, box, Wt, whist, wforce, mats, model, reset_on_sep, gravity, dt, Bd):
    """A run's setup force evaluation (no history update, no integration); bond loads first."""
    first, nbr, pk, hist, rollh, touch = L
    lo, hi, per, skin, cell = box
    W, wkind, wtyp = Wt
    Lp, hL = periodic_lengths(lo, hi, per)
    P[:, 3:5] = 0.0
    BD.external_forces(P)
    BD.forces(P, I, Bd, Lp, hL, dt, np.bool_(False), np.int64(0), first, nbr, pk, S[0].shape[0] - 1)
    sweep(S, P, I, first, nbr, pk, hist, rollh, touch, Lp, hL, mats, model, reset_on_sep, gravity,
          W, wkind, wtyp, whist, wforce, np.bool_(False), dt, np.int64(0), np.int64(0), 6)


@njit(**FLAGS)
def advance(nsteps, step, dt, P, I, L, S, box, Wt, whist, wforce, mats, model, reset_on_sep, gravity, threads, Bd):
    """Advance ``nsteps`` velocity-Verlet steps, one sweep per step (see the module docstring).

    The same step as :func:`engine.kernels.advance`: kick, drift, rebuild
    when a particle or a wall has moved half the skin, forces, kick; the
    next step's kick and drift are done in the sweep.  Bonds (``Bd``,
    :mod:`engine.bonds`) add their loads before the sweep (the drifted
    positions, the half-step velocities), after the orientations are
    advanced (objective law), with the constant external forces
    (``P[:, 10]``).  Returns (step, L, S, rebuilds, lost_id,
    bonds broken) with lost_id -1 unless a particle left the box.
    """
    nbroken = 0
    bonded = Bd[0].shape[0] > 0
    quats = bonded and Bd[7][0] == 2
    external = P.shape[1] > 10
    lo, hi, per, skin, cell = box
    W, wkind, wtyp = Wt
    Lp, hL = periodic_lengths(lo, hi, per)
    nreb = 0
    step += 1
    K.initial_integrate(P[:, 0], P[:, 1], P[:, 2], P[:, 3], P[:, 4], I[0], I[1], I[3], P[:, 5], P[:, 6], I[4], step, dt)
    P[:, 3:5] = 0.0
    wmove = _move_walls(W, dt)
    d2 = K.max_disp_sq(P[:, 0], P[:, 7], lo, hi, per)
    for s in range(nsteps):
        if max(d2, wmove) > 0.25 * skin * skin:
            L, S, lost = rebuild(P, I, whist, L, box, Wt, threads, S, Bd)
            nreb += 1
            if lost >= 0:
                return step, L, S, nreb, lost, nbroken
            wmove = 0.0
        first, nbr, pk, hist, rollh, touch = L
        if quats:
            BD.rotate_quaternions(P, dt, threads)
        if external:
            BD.external_forces(P)
        if bonded:  # (skipped calls: a two-sphere scene spends 2 us a step, a call costs 0.2 us)
            nbroken += BD.forces(P, I, Bd, Lp, hL, dt, np.bool_(True), step, first, nbr, pk, threads)
        last = s == nsteps - 1
        d2 = sweep(S, P, I, first, nbr, pk, hist, rollh, touch, Lp, hL, mats, model, reset_on_sep, gravity,
                   W, wkind, wtyp, whist, wforce, np.bool_(True), dt, np.int64(1 if last else 2), step + 1, 6)
        if not last:
            step += 1
            wmove = _move_walls(W, dt)
    return step, L, S, nreb, -1.0, nbroken


#: the parts :func:`profile` separates, in the order the sweep adds them
PARTS = ("touch test, gather and compaction", "second gather (epsd2, several types)", "law", "scatter",
         "integration and body forces", "walls")


def profile(system, mats, model, gravity, dt, steps=20, repeats=5) -> dict:
    """Seconds per step of the sweep stopped after each part (from the same state; the fastest of ``repeats``).

    ``system`` is an :class:`engine.system.System` after its setup; its state is restored after every
    measurement.  The parts are cumulative: part k's cost is the difference to part k-1.
    """
    Lp, hL = periodic_lengths(system.lo, system.hi, system.per)
    arrays = (system.P, system.hist, system.rollh, system.touch, system.whist, system.W)
    saved = [a.copy() for a in arrays]
    out = {}
    for upto, name in enumerate(PARTS, start=1):
        best = np.inf
        for _ in range(repeats):
            t0 = time.perf_counter()
            _repeat(steps, system.S, system.P, system.I, system.first, system.nbr, system.pk, system.hist,
                    system.rollh, system.touch, Lp, hL, mats, model, gravity, system.W, system.wkind, system.wtyp,
                    system.whist, system.wforce, dt, system.step, upto)
            best = min(best, (time.perf_counter() - t0) / steps)
            for a, b in zip(arrays, saved):
                a[:] = b
        out[name] = best
    return out


@njit(**FLAGS)
def _repeat(steps, S, P, I, first, nbr, pk, hist, rollh, touch, Lp, hL, mats, model, gravity, W, wkind, wtyp, whist,
            wforce, dt, step, upto):
    for s in range(steps):
        sweep(S, P, I, first, nbr, pk, hist, rollh, touch, Lp, hL, mats, model, np.bool_(False), gravity, W, wkind,
              wtyp, whist, wforce, np.bool_(True), dt, np.int64(2), step + 1 + s, upto)


def thread_shares(system, mats, model, gravity, dt, steps=20, repeats=15) -> dict:
    """Seconds per step of the whole sweep on the system's threads, and of each thread's share of it (its
    range, then its second region) run alone on one thread; interleaved, the fastest of ``repeats``.

    If the shares were independent, the step would take the slowest range plus the slowest second
    region; the measured step over that sum is the cost of running them at the same time.
    """
    import numba

    Lp, hL = periodic_lengths(system.lo, system.hi, system.per)
    arrays = (system.P, system.hist, system.rollh, system.touch, system.whist, system.W)
    saved = [a.copy() for a in arrays]
    nt = system.S[0].shape[0] - 1
    threads = numba.get_num_threads()
    args = (system.S, system.P, system.I, system.pk, system.hist, system.rollh, system.touch, Lp, hL, mats, model,
            gravity, system.W, system.wkind, system.wtyp, system.whist, dt, system.step)
    runs = [("step", None, False)] + [(f"{'second region' if sec else 'range'} {t}", t, sec)
                                      for t in range(nt) for sec in (False, True)]
    best = {}
    try:
        for _ in range(repeats):
            for name, t, sec in runs:
                numba.set_num_threads(threads if t is None else 1)
                t0 = time.perf_counter()
                if t is None:
                    _repeat(steps, system.S, system.P, system.I, system.first, system.nbr, system.pk, system.hist,
                            system.rollh, system.touch, Lp, hL, mats, model, gravity, system.W, system.wkind,
                            system.wtyp, system.whist, system.wforce, dt, system.step, 6)
                else:
                    _repeat_share(steps, t, sec, *args)
                best[name] = min(best.get(name, np.inf), (time.perf_counter() - t0) / steps)
                for a, b in zip(arrays, saved):
                    a[:] = b
    finally:
        numba.set_num_threads(threads)
    return best


@njit(**FLAGS)
def _repeat_share(steps, t, second, S, P, I, pk, hist, rollh, touch, Lp, hL, mats, model, gravity, W, wkind, wtyp,
                  whist, dt, step):
    ranges, ext, pwf, pwl, dj, dv, ndef, bfl, bin_, wft, dmax, nbr, first, ptype = S
    for s in range(steps):
        if second:
            _finish_ext(t, ranges, P, I, gravity, dt, 2, step + 1 + s, dmax, ext, dj, dv, ndef, 6)
        else:
            ndef[t * PAD] = _sweep_range(t, ranges[t], ranges[t + 1], P, I, first, nbr, pk, hist, rollh, touch, Lp,
                                         hL, mats, model, False, gravity, W, wkind, wtyp, whist, pwf, pwl, ext, ptype,
                                         bfl, bin_, wft, dmax, dj[t], dv[t], True, dt, 2, step + 1 + s, 6)
