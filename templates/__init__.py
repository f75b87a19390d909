"""LIGGGHTS input-deck templates of demwf (Jinja), installed as the package data ``demwf_templates``.

Read with :func:`importlib.resources.files` by :mod:`demwf.engines.liggghts.deck`; every number in them is
computed by demwf, the templates only lay the commands out.
"""
