"""demwf reference engine (Numba). Filled in by the reference-engine issue."""
