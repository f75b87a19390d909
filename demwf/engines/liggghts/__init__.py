"""The LIGGGHTS-PUBLIC 3.8.0 engine: deck and data file (:mod:`.deck`), the run and its streamed output
(:mod:`.engine`, :mod:`.output`), the process group it runs in (:mod:`.processes`) and the source's insertion
route to specimens (:mod:`.insertion`).  The deck templates are the package data ``demwf_templates``."""
