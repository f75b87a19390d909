"""One run of the reference engine as arrays: setup and advance between output events.

This module and :mod:`engine.kernels` import nothing from demwf: they take
plain numpy arrays (SI units) and numbers.  The caller (demwf's adapter,
``demwf.engines.reference``) computes every physics constant and decides when
to stop for output.

Arrays (``P`` and ``I`` are permuted in place at every neighbour rebuild;
``I[5]`` keeps the ids so the caller can read the state back in id order):

``P`` (8, N, 3)
    position, velocity, omega, force, torque, prescribed velocity, position at
    the start of the prescribed motion, position at the last rebuild.
``I`` (6, N)
    radius [m], mass [kg], type index (0-based), mode (0 integrated, 1
    prescribed), step at which the prescribed motion started, id.
``W`` (5, nw, 3)
    wall point [m], unit direction, (radius, length, -) [m], velocity [m/s],
    point at the last rebuild.
``mats`` (7, T, T)
    per type pair: E* [Pa], G* [Pa], normal and tangential damping prefactors
    (gamma = c sqrt(sqrt(R* d) m*)), friction, cohesion energy density
    [J/m^3], rolling friction.
``model`` (5,) int64
    tangential (0 no_history, 1 history), cohesion (0 none, 1 sjkr, 2 sjkr2,
    3 doubled), rolling (0 none, 1 cdt, 2 epsd2), limitForce, tangential_reduce.
"""

from __future__ import annotations

import numpy as np

from . import kernels as K


class LostParticle(Exception):
    """A particle left the box through a non-periodic side."""

    def __init__(self, pid: int):
        super().__init__(f"particle id {pid} left the box through a non-periodic side (lost atoms)")
        self.id = pid


class System:
    """Mutable arrays of one run (only the methods below change them).

    Parameters
    ----------
    P, I : arrays
        Particle arrays as described in the module docstring.
    W, wkind, wtyp : arrays
        Walls (``wkind`` 0 plane, 1 cylinder; ``wtyp`` 0-based type index).
    lo, hi : (3,) arrays, per : (3,) bool array
        Box [m] and periodicity.
    skin : float
        Neighbour skin [m]; a rebuild happens when a particle or wall has
        moved half of it.
    threads : int
        Numba threads the force loop uses (per-thread buffers above 1).
    """

    def __init__(self, P, I, W, wkind, wtyp, lo, hi, per, skin, threads):
        n = P.shape[1]
        nw = W.shape[1]
        self.P, self.I, self.W, self.wkind, self.wtyp = P, I, W, wkind, wtyp
        self.lo, self.hi, self.per = lo, hi, per
        self.skin = skin
        self.cell = 2.0 * float(I[0].max()) + skin
        self.whist = np.zeros((n, nw, 6))  # tangential spring, epsd2 torque per particle and wall
        self.first = np.zeros(n + 1, np.int64)
        self.nbr = np.zeros(0, np.int64)
        self.pk = np.zeros((0, 2))
        self.hist = np.zeros((0, 3))
        self.rollh = np.zeros((0, 3))
        self.touch = np.zeros(0, np.bool_)
        self.fbuf = np.zeros((threads, n if threads > 1 else 0, 3))
        self.tbuf = np.zeros((threads, n if threads > 1 else 0, 3))
        self.wforce = np.zeros((nw, 3))
        self.wfirst = np.zeros(nw + 1, np.int64)
        self.wlist = np.zeros(0, np.int64)
        self.step = 0
        self.rebuilds = 0
        self._order_at = -1
        self._order_cache = None

    def _check(self, lost):
        if lost >= 0:
            raise LostParticle(int(lost))

    def set_motion(self, rows, prescribed: bool, velocity) -> None:
        """Start a prescribed motion (or free integration) of the particles at ``rows`` from now."""
        self.I[3, rows] = 1.0 if prescribed else 0.0
        self.P[5, rows] = velocity
        self.P[6, rows] = self.P[0, rows]
        self.I[4, rows] = self.step

    def _order(self) -> np.ndarray:
        """Rows in id order (recomputed only after a rebuild permuted them)."""
        if self._order_at != self.rebuilds:
            self._order_cache = np.argsort(self.I[5], kind="stable")
            self._order_at = self.rebuilds
        return self._order_cache

    def rows_of(self, ids) -> np.ndarray:
        """Current rows of the particles with ``ids``."""
        order = self._order()
        return order[np.searchsorted(self.I[5][order], ids)]

    def setup(self, mats, model, reset, gravity, dt) -> None:
        """Start of a stage (as LIGGGHTS' run setup): rebuild, then forces without history update.

        ``gravity`` is the body-force array (g_x, g_y, g_z [m/s^2], viscous drag c [kg/s]).
        """
        (self.first, self.nbr, self.pk, self.hist, self.rollh, self.touch, self.wfirst, self.wlist,
         lost) = K.rebuild(
            self.P, self.I, self.whist, self.first, self.nbr, self.hist, self.rollh, self.touch,
            self.lo, self.hi, self.per, self.skin, self.cell, self.W, self.wkind)
        self.rebuilds += 1
        self._check(lost)
        K.forces(self.P, self.I, self.first, self.nbr, self.pk, self.hist, self.rollh, self.touch, self.lo, self.hi,
                 self.per, mats, model, reset, gravity, self.W, self.wkind, self.wtyp, self.whist, self.wforce,
                 self.wfirst, self.wlist, self.fbuf, self.tbuf, False, dt)

    def advance(self, n, dt, mats, model, reset, gravity) -> None:
        """``n`` velocity-Verlet steps."""
        (self.step, self.first, self.nbr, self.pk, self.hist, self.rollh, self.touch, self.wfirst, self.wlist, nreb,
         lost) = K.advance(
            n, self.step, dt, self.P, self.I, self.first, self.nbr, self.pk, self.hist, self.rollh, self.touch,
            self.lo, self.hi, self.per, self.skin, self.cell, mats, model, reset, gravity, self.W, self.wkind,
            self.wtyp, self.whist, self.wforce, self.wfirst, self.wlist, self.fbuf, self.tbuf)
        self.rebuilds += nreb
        self._check(lost)

    def state(self) -> tuple[np.ndarray, dict]:
        """(ids, {position, velocity, omega, force}) in id order (copies)."""
        order = self._order()
        P = self.P
        return (self.I[5][order].astype(np.int64),
                {"position": P[0][order], "velocity": P[1][order], "omega": P[2][order], "force": P[3][order]})

    def rows_state(self, rows) -> dict:
        """position/velocity/omega/force of the particles at ``rows`` (copies)."""
        P = self.P
        return {"position": P[0][rows], "velocity": P[1][rows], "omega": P[2][rows], "force": P[3][rows]}

    @property
    def contacts(self) -> int:
        return int(self.touch.sum())
