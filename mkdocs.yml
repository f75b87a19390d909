site_name: demwf
site_description: Virtual material tests with the Discrete Element Method
docs_dir: docs
site_dir: site
strict: true
exclude_docs: |
  hooks/
hooks:
  - docs/hooks/generate.py
validation:
  omitted_files: warn
  absolute_links: warn
  unrecognized_links: warn
  anchors: warn
markdown_extensions:
  - tables
  - toc:
      permalink: true
  - admonition
plugins:
  - search
  - mkdocstrings:
      handlers:
        python:
          options:
            docstring_style: numpy
            show_source: false
            show_root_heading: true
            heading_level: 3
nav:
  - Home: index.md
  - Tutorial: tutorial.md
  - Experiments:
      - Overview: experiments/index.md
      - force-law: experiments/force-law.md
      - pair-tensile: experiments/pair-tensile.md
      - pair-shear: experiments/pair-shear.md
      - impact: experiments/impact.md
      - pour: experiments/pour.md
      - flatten-bed: experiments/flatten-bed.md
      - indent-bed: experiments/indent-bed.md
      - form-beam: experiments/form-beam.md
      - bend-3pt: experiments/bend-3pt.md
      - pair-bonded: experiments/pair-bonded.md
      - beam-bonded: experiments/beam-bonded.md
      - lattice-bonded: experiments/lattice-bonded.md
  - Engines: engines.md
  - Result schema: result-schema.md
  - Calibration: calibration.md
  - Run directories and faults: runs.md
  - Python API: api.md
  - Command line: cli.md
  - Adding an experiment: adding-an-experiment.md
  - Reports:
      - Overview: reports/index.md
      - Physics and LIGGGHTS facts: reports/physics.md
      - LIGGGHTS on the pair tests: reports/validation.md
      - Reference engine: reports/reference-engine.md
      - Specimens at scale: reports/specimens.md
      - Moving tools: reports/tools.md
      - Indentation: reports/indentation.md
      - Bending: reports/bending.md
      - Bonds: reports/bonds.md
      - Sweeps and charts: reports/sweeps.md
      - The suite's wall time: reports/ci.md
