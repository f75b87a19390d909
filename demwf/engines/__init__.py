"""Engines: each takes a Scene and returns Frames plus metadata for the result file.

``liggghts`` renders a template and runs the external binary; ``reference``
is demwf's own Numba engine (package ``engine``).
"""

from ..errors import InputError

ENGINES = ("liggghts", "reference")


def get(name: str):
    """The engine module called ``name``."""
    if name == "liggghts":
        from . import liggghts

        return liggghts
    if name == "reference":
        from engine import driver

        return driver
    raise InputError(f"--engine = {name!r}: allowed values {', '.join(ENGINES)}")
