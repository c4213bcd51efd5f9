site_name: skfric
site_description: Frictional sliding of a 3D viscoelastic block on a rigid substrate (FEM)
docs_dir: docs
strict: true
theme:
  name: readthedocs
nav:
  - Home: index.md
  - Quick start: quickstart.md
  - The model: model.md
  - Friction laws: laws.md
  - Simplified models: analysis.md
  - Reproducing the paper: reproducing.md
  - Long runs and sweeps: sweeps.md
  - Performance: performance.md
  - API reference: api.md
plugins:
  - search
  - mkdocstrings:
      handlers:
        python:
          options:
            docstring_style: numpy
            show_source: false
            members_order: source
markdown_extensions:
  - pymdownx.arithmatex:
      generic: true
  - admonition
  - tables
extra_javascript:
  - https://cdn.jsdelivr.net/npm/mathjax@3/es5/tex-mml-chtml.js
