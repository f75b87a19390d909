"""The Scene: one validated description of a DEM simulation, pure data.

:class:`Scene` (:mod:`.model`) holds a small header (materials, contact model, walls, box, time step, stages,
outputs) and two tables as arrays: the particles (:class:`ParticleTable`, :mod:`.particles`) and the bonds
(:class:`BondTable` under a :class:`BondModel`, :mod:`.bonds`).  :func:`stage_plan` (:mod:`.plan`) works out
once per Scene what holds during each stage; :mod:`.meshes` gives the tools' triangle meshes; :mod:`.files`
reads scene files.  Validation never touches a file: particle and bond sources (files, recipes, specimens)
are read by :mod:`demwf.specimens.sources` before it.
"""

from demwf.scene.bonds import BondModel, BondTable
from demwf.scene.model import (
                               MAX_STEPS,
                               Box,
                               ContactModel,
                               Interactions,
                               Material,
                               Motion,
                               Output,
                               Probe,
                               Scene,
                               Stage,
                               TimeStep,
                               Wall,
)
from demwf.scene.particles import ParticleTable
from demwf.scene.plan import stage_plan

__all__ = ["Scene", "Material", "Motion", "ContactModel", "Interactions", "Wall", "Box", "TimeStep", "Stage",
           "Probe", "Output", "MAX_STEPS", "ParticleTable", "BondModel", "BondTable", "stage_plan"]
