"""One run of the reference engine as arrays: setup and advance between output events.

This module and :mod:`engine.kernels` import nothing from demwf: they take
plain numpy arrays (SI units) and numbers.  The caller (demwf's adapter,
``demwf.engines.reference``) computes every physics constant and decides when
to stop for output.

Arrays (``P`` and ``I`` are permuted in place at every neighbour rebuild;
``I[5]`` keeps the ids so the caller can read the state back in id order):

``P`` (N, 8, 3), (N, 10, 3) with bonds, (N, 11, 3) with external forces
    per particle: position, velocity, omega, force, torque, prescribed
    velocity, position at the start of the prescribed motion, position at the
    last rebuild (interleaved, so a contact's gather and scatter touch two
    cache lines of each particle); then the orientation quaternion
    (w, x, y, z) in rows 8 and 9 (:mod:`engine.bonds`) and a constant
    external force [N] in row 10.
``I`` (6, N)
    radius [m], mass [kg], type index (0-based), mode (0 integrated, 1
    prescribed), step at which the prescribed motion started, id.
``W`` (5, nw, 3)
    wall point [m], unit direction, (radius, length, -) [m], velocity [m/s],
    point at the last rebuild.
``mats`` (8, T, T)
    per type pair: E* [Pa], G* [Pa], normal and tangential damping prefactors
    (gamma = c sqrt(sqrt(R* d) m*)), friction, cohesion energy density
    [J/m^3], rolling friction, cohesion offset factor (the cohesive overlap
    is the overlap less this times the radius sum; block kernel only).
``model`` (5,) int64
    tangential (0 no_history, 1 history), cohesion (0 none, 1 sjkr, 2 sjkr2,
    3 doubled, 4 sjkr2 with a cohesion radius: block kernel only), rolling (0 none, 1 cdt, 2 epsd2), limitForce, tangential_reduce.
"""

from __future__ import annotations

import numpy as np

from demwf_engine import bonds as BD
from demwf_engine import kernels as K
from demwf_engine import small as SM
from demwf_engine import sweep as B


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
        Numba threads the force loop uses.
    bonds : tuple, optional
        The bond group of :mod:`engine.bonds` (block kernel only).
    kernel : {"block", "scalar"}
        ``block``: the block sweep of :mod:`engine.sweep` (gather, vectorised
        law, scatter, one sweep per step, threads owning particle ranges);
        ``scalar``: the contact-by-contact loop of :mod:`engine.kernels` (per-thread
        force buffers), kept as the reference the block sweep is tested against.
    small : bool, optional
        With the block kernel: step with the fused serial loop of :mod:`engine.small` (same lists, same
        round-off class) instead of the block sweep.  Default: when the scene is small
        (:func:`engine.small.takes`).
    """

    def __init__(self, P, I, W, wkind, wtyp, lo, hi, per, skin, threads, kernel="block", bonds=None, small=None):
        n = P.shape[0]
        self.bonds = BD.empty() if bonds is None else bonds
        if len(self.bonds[0]) and kernel != "block":
            raise ValueError("bonds run on the block kernel only")
        self.broken = 0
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
        nbuf = n if threads > 1 and kernel == "scalar" else 0
        self.fbuf = np.zeros((threads, nbuf, 3))
        self.tbuf = np.zeros((threads, nbuf, 3))
        self.wforce = np.zeros((nw, 3))
        self.wfirst = np.zeros(nw + 1, np.int64)
        self.wlist = np.zeros(0, np.int64)
        self.kernel = kernel
        self.small = small
        self.threads = threads
        self.S = B.partition(self.first, self.nbr, self.wfirst, self.wlist, n, nw, threads,
                             *B.block_buffers(threads, nw), I[2])
        self.step = 0
        self.rebuilds = 0
        self._order_at = -1
        self._order_cache = None

    def _check(self, lost):
        if lost >= 0:
            raise LostParticle(int(lost))

    def set_force(self, rows, force) -> None:
        """The constant external force [N] on the particles at ``rows`` from now (needs P's row 10)."""
        self.P[rows, 10] = force

    def set_motion(self, rows, prescribed: bool, velocity, omega=None, spin: bool = True) -> None:
        """Start a prescribed motion (or free integration) of the particles at ``rows`` from now; ``omega``
        [rad/s], when given, is their prescribed spin (kept: prescribed particles are not integrated);
        ``spin = False`` integrates free particles without rotation (their spin stays as it is)."""
        self.I[3, rows] = 1.0 if prescribed else (0.0 if spin else 2.0)
        self.P[rows, 5] = velocity
        if omega is not None:
            self.P[rows, 2] = omega
        self.P[rows, 6] = self.P[rows, 0]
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

    def _lists(self):
        return self.first, self.nbr, self.pk, self.hist, self.rollh, self.touch

    def _set_lists(self, L):
        self.first, self.nbr, self.pk, self.hist, self.rollh, self.touch = L

    def setup(self, mats, model, reset, gravity, dt) -> None:
        """Start of a stage (as LIGGGHTS' run setup): rebuild, then forces without history update.

        ``gravity`` is the body-force array (g_x, g_y, g_z [m/s^2], viscous drag c [kg/s]).
        """
        box = (self.lo, self.hi, self.per, self.skin, self.cell)
        Wt = (self.W, self.wkind, self.wtyp)
        if self.kernel == "block":
            L, self.S, lost = B.rebuild(self.P, self.I, self.whist, self._lists(), box, Wt, self.threads, self.S,
                                        self.bonds)
            self._set_lists(L)
            self.rebuilds += 1
            self._check(lost)
            setup_forces = SM.setup_forces if self.loop(model) == "small" else B.setup_forces
            setup_forces(self.P, self.I, L, self.S, box, Wt, self.whist, self.wforce, mats, model, reset,
                         gravity, dt, self.bonds)
            return
        (self.first, self.nbr, self.pk, self.hist, self.rollh, self.touch, self.wfirst, self.wlist,
         lost) = K.rebuild(
            self.P, self.I, self.whist, self.first, self.nbr, self.hist, self.rollh, self.touch,
            self.lo, self.hi, self.per, self.skin, self.cell, self.W, self.wkind, self.threads)
        self.rebuilds += 1
        self._check(lost)
        K.forces(self.P, self.I, self.first, self.nbr, self.pk, self.hist, self.rollh, self.touch, self.lo, self.hi,
                 self.per, mats, model, reset, gravity, self.W, self.wkind, self.wtyp, self.whist, self.wforce,
                 self.wfirst, self.wlist, self.fbuf, self.tbuf, False, dt)

    def loop(self, model) -> str:
        """The step loop :meth:`advance` takes with the model codes ``model``: "small", "sweep" or "scalar"."""
        if self.kernel != "block":
            return "scalar"
        small = SM.takes(self.P.shape[0], model) if self.small is None else self.small and int(model[1]) != 4
        return "small" if small else "sweep"

    def advance(self, n, dt, mats, model, reset, gravity) -> None:
        """``n`` velocity-Verlet steps."""
        if self.kernel == "block":
            step_loop = SM.advance if self.loop(model) == "small" else B.advance
            self.step, L, self.S, nreb, lost, nbroken = step_loop(
                n, self.step, dt, self.P, self.I, self._lists(), self.S, (self.lo, self.hi, self.per, self.skin,
                                                                            self.cell),
                (self.W, self.wkind, self.wtyp), self.whist, self.wforce, mats, model, reset, gravity, self.threads,
                self.bonds)
            self._set_lists(L)
            self.broken += nbroken
        else:
            (self.step, self.first, self.nbr, self.pk, self.hist, self.rollh, self.touch, self.wfirst, self.wlist,
             nreb, lost) = K.advance(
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
                {"position": P[order, 0], "velocity": P[order, 1], "omega": P[order, 2], "force": P[order, 3]})

    def rows_state(self, rows) -> dict:
        """position/velocity/omega/force of the particles at ``rows`` (copies)."""
        P = self.P
        return {"position": P[rows, 0], "velocity": P[rows, 1], "omega": P[rows, 2], "force": P[rows, 3]}

    def orientations(self) -> tuple[np.ndarray, np.ndarray]:
        """(ids, quaternions (N, 4) as w, x, y, z) in id order; identity without bonds' orientation rows."""
        order = self._order()
        ids = self.I[5][order].astype(np.int64)
        if self.P.shape[1] < 10:
            q = np.zeros((len(ids), 4))
            q[:, 0] = 1.0
            return ids, q
        P = self.P[order]
        return ids, np.column_stack([P[:, 8, 0], P[:, 8, 1], P[:, 8, 2], P[:, 9, 0]])

    def bond_positions(self, rows) -> np.ndarray:
        """Midpoints [m] of the bonds at ``rows`` of the bond group (minimum image along periodic sides)."""
        r = self.bonds[1][rows]
        xi, xj = self.P[r[:, 0], 0], self.P[r[:, 1], 0]
        span = self.hi - self.lo
        d = xj - xi
        d = d - np.where(self.per, span * np.round(d / span), 0.0)
        return xi + 0.5 * d

    @property
    def contacts(self) -> int:
        return int(self.touch.sum())
