"""demwf's reference engine: Numba kernels and array state (installed as ``demwf_engine``).

It imports nothing from demwf (an import-linter contract checks it): demwf.engines.reference turns a Scene into
its arrays and its results into a result file.  ``system`` holds the state and the time loop, ``sweep`` the
block contact sweep, ``bonds`` the bond laws; see their docstrings for the models and their sources.
"""
