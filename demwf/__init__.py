"""demwf: virtual material tests with the Discrete Element Method.

One :class:`~demwf.scene.Scene` describes a simulation; engines
(:mod:`demwf.engines`) run it and write a result file read by
:class:`~demwf.result.Result`; analyses are pure functions of a result;
experiments (:mod:`demwf.experiments`) bundle scene builder, template,
analyses and plots.
"""

__version__ = "0.1.0"

from .errors import DemwfError, EngineError, InputError  # noqa: E402,F401
from .result import Result  # noqa: E402,F401
from .scene import Scene  # noqa: E402,F401
