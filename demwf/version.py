"""The version of demwf (one place: the package metadata and every result file take it from here)."""

__version__ = "0.1.0"
