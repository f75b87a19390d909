"""Engines: each takes a Scene and returns Frames plus metadata for the result file.

``liggghts`` renders a template and runs the external binary; ``reference``
(demwf's own Numba engine, package ``engine``) arrives with its own issue.
"""

from ..errors import InputError

ENGINES = ("liggghts",)


def get(name: str):
    """The engine module called ``name``."""
    if name == "liggghts":
        from . import liggghts

        return liggghts
    raise InputError(f"--engine = {name!r}: allowed values {', '.join(ENGINES)}")
