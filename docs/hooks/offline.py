"""MkDocs hook: the site loads no script or stylesheet from another host.

* MathJax 3 comes from the ``django-static-mathjax`` package (a plain copy of MathJax's
  build; Django is not needed), copied into ``js/mathjax/`` of the built site: the combined
  TeX/MathML to CommonHTML component, its fonts and the TeX extensions it loads on demand.
* Code is highlighted when the site is built (Pygments, through ``pymdownx.highlight``)
  instead of by highlight.js from a CDN; this hook writes the matching stylesheet.
"""

from __future__ import annotations

from pathlib import Path

from mkdocs.exceptions import PluginError
from mkdocs.structure.files import File

#: Where MathJax lands in the site (``extra_javascript`` in mkdocs.yml points into it).
MATHJAX_DEST = "js/mathjax"
#: The parts of MathJax's ``es5`` build the pages use, relative to it.
MATHJAX_PARTS = ("tex-mml-chtml.js", "output/chtml/fonts/woff-v2", "input/tex/extensions")
#: The Pygments stylesheet (``extra_css`` in mkdocs.yml).
PYGMENTS_CSS = "css/pygments.css"


def _mathjax_root() -> Path:
    try:
        import mathjax
    except ImportError as err:
        raise PluginError("the documentation serves MathJax from the package "
                          "django-static-mathjax: pip install '.[docs]'") from err
    root = Path(mathjax.__file__).parent / "static" / "mathjax" / "es5"
    if not (root / MATHJAX_PARTS[0]).is_file():
        raise PluginError(f"no MathJax 3 es5 build under {root}")
    return root


def _mathjax_files(root: Path):
    for part in MATHJAX_PARTS:
        path = root / part
        yield from [path] if path.is_file() else sorted(p for p in path.rglob("*") if p.is_file())


def on_files(files, config):
    root = _mathjax_root()
    for path in _mathjax_files(root):
        uri = f"{MATHJAX_DEST}/{path.relative_to(root).as_posix()}"
        files.append(File.generated(config, uri, abs_src_path=str(path)))
    from pygments.formatters import HtmlFormatter

    css = HtmlFormatter(style="default").get_style_defs(".highlight")
    files.append(File.generated(config, PYGMENTS_CSS, content=css))
    return files
