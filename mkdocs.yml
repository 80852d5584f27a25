site_name: tmpopt
site_description: Optimal design of Tachi-Miura polyhedron origami spring jumpers
theme:
  name: material
  features: [navigation.sections, navigation.top, search.highlight, content.code.copy]
hooks:
  - docs/hooks.py
markdown_extensions:
  - tables
  - admonition
  - toc:
      permalink: true
  - pymdownx.highlight
  - pymdownx.superfences
plugins:
  - search
  - mkdocstrings:
      handlers:
        python:
          paths: [.]
          options:
            docstring_style: numpy
            show_source: false
            show_root_heading: true
            members_order: source
            filters: ["!^_"]
nav:
  - Home: index.md
  - Guides:
      - Command line: commands.md
      - Problem files: problem-files.md
      - Python API: python-api.md
      - Designing (tmpopt solve): solve.md
      - The front (tmpopt pareto): pareto.md
      - A linear TMP (tmpopt fit-linear): fit-linear.md
      - Parametric studies (tmpopt sweep): sweep.md
      - Calibration (tmpopt calibrate): calibration.md
      - Measurement files (tmpopt check-data): measurement-files.md
      - Scatter from a batch of builds (tmpopt scatter): scatter.md
      - Planning the next experiment (tmpopt plan): planning.md
      - The crease pattern (tmpopt pattern): pattern.md
      - The interactive report (tmpopt report): report.md
      - Buildability (footprint, slenderness): buildability.md
      - Robust design (experimental): robust.md
  - The model, and where it stops: model.md
  - Reproduction of the thesis: reproduction.md
  - Results in this repository: results.md
  - Layout: layout.md
  - API reference:
      - reference/index.md
      - Model: reference/model.md
      - Numerics: reference/numerics.md
      - Design: reference/design.md
      - Calibration: reference/calibration.md
      - Runtime: reference/runtime.md
exclude_docs: |
  hooks.py
