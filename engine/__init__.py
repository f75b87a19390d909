"""demwf's reference engine: Numba kernels and array state (installed as ``demwf_engine``).

It imports nothing from demwf (an import-linter contract checks it): demwf.engines.reference turns a Scene into
its arrays and its results into a result file.  ``system`` holds the state and the time loop, ``sweep`` the
block contact sweep, ``bonds`` the bond laws; see their docstrings for the models and their sources.

Compilation: Numba compiles a function once per tuple of argument types, and a literal constant (``0``,
``True``) is a type of its own, so a call with a literal compiles the whole call tree beneath it again (a run's
setup evaluation, called with ``False`` and ``0``, compiled the sweep a second time).  Calls therefore pass
flags and counts as run-time values (``np.int64(0)``, ``np.bool_(True)``); where a constant matters to the
generated loops it is made one at the leaf (``sweep._block_law``), and the small loop keeps its two
compilations (setup and steps), whose inlined law differs in round-off otherwise.

Numba's cache checks each function against its own source file only: a kernel cached from ``sweep.py`` keeps
the code it took from ``kernels.py`` after ``kernels.py`` changes.  After editing one engine file, delete
``engine/__pycache__/*.nbi`` and ``*.nbc`` (an installed package replaces all its files, so an upgrade
recompiles everything).
"""
