"""The reference engine's adapter: Scene and stage plan -> arrays -> ``engine`` kernels -> result file.

It follows LIGGGHTS' run structure so that both engines sample the same
states (:mod:`demwf.scene.plan`): every stage is a setup (neighbour rebuild and a
force evaluation without history update) followed by its steps; particles
with a prescribed motion follow ``fix move linear`` (x = x0 + v (step -
step0) dt from the stage where the motion was set), the others ``fix
nve/sphere``.  Reduced masses come from the two particles' masses (no ``fix
freeze``), walls use the particle's mass.  A wall whose velocity changes at
a stage start is at rest during that stage's setup force evaluation, as
LIGGGHTS' ``fix move/mesh`` leaves a mesh there (the first half-kick of the
stage uses those forces).  The engine stops for output at the
planned sample and frame steps and at least every ``2e6`` particle-steps, so
a signal (SIGINT, SIGTERM) interrupts it within about a second.
"""

from __future__ import annotations

import os

_LAYER = os.environ.setdefault("NUMBA_THREADING_LAYER", "omp")

import numba  # noqa: E402

# numba reads its configuration when it is first imported: if that happened before this package, the
# environment above came too late, so set the layer (TBB costs about 35 us per parallel region, OpenMP 2-3 us)
numba.config.THREADING_LAYER = _LAYER
