site_name: skfric
site_description: Frictional sliding of a 3D viscoelastic block on a rigid substrate (FEM)
site_url: https://skfric.github.io/skfric/
repo_url: https://github.com/skfric/skfric
docs_dir: docs
strict: true
theme:
  name: readthedocs
  # highlight.js would come from a CDN: the code is highlighted at build time (Pygments)
  highlightjs: false
# the hooks are build code, not pages
exclude_docs: |
  /hooks/
hooks:
  - docs/hooks/offline.py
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
  - pymdownx.highlight:
      use_pygments: true
  - pymdownx.superfences
# both written into the site by docs/hooks/offline.py: the site works offline
extra_javascript:
  - js/mathjax/tex-mml-chtml.js
extra_css:
  - css/pygments.css
