"""The documentation runs: its Python examples execute, and the site builds for offline use.

Code blocks
-----------
Every ```` ```python ```` block of ``docs/*.md`` and ``README.md`` is one test case, named
``page.md:line``. A case runs in a new temporary working directory, in a fresh module
namespace: first the earlier blocks of the same page, in order, then its own block, so a
block may use what the page defined before it. Each block runs from a file of its own
(``page_line.py`` in that directory), as a reader's script would. Other fences (``bash``, ``text``) are not run.

An HTML comment on the line just before the opening fence marks a block (it does not show in
the rendered page):

* ``<!-- slow -->``: the block takes more than a few seconds (a full simulation, say); it
  becomes a ``slow`` case (``python -m pytest -m slow``). A fast case does not run the
  earlier slow blocks of its page, so a fast block must not depend on a slow one. A fast
  case that runs past ``FAST_LIMIT_S`` fails and names the block to mark.
* ``<!-- skip: reason -->``: the block cannot run here (it needs a cluster or a package
  that the tests do not install); the case is skipped with the reason. Earlier cases do
  not run it either.

The site
--------
``mkdocs build --strict`` runs once per session (about two seconds) and the tests read its
HTML: the API reference shows the signatures' defaults, and no page loads a script or a
stylesheet from another host (MathJax comes with the site).
"""

from __future__ import annotations

import ast
import contextlib
import re
import signal
import subprocess
import sys
import types
from dataclasses import dataclass
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parent.parent
PAGES = sorted((ROOT / "docs").glob("*.md")) + [ROOT / "README.md"]

#: Seconds a case without the slow mark may take (its earlier blocks included).
FAST_LIMIT_S = 60

_FENCE = re.compile(r"^```(\S*)\s*$")
_MARK = re.compile(r"^<!--\s*(slow|skip:\s*(?P<reason>.+?))\s*-->\s*$")


@dataclass(frozen=True)
class Block:
    """One fenced Python block of a page."""

    page: str
    line: int  # of the opening fence, 1-based
    source: str
    slow: bool = False
    skip: str | None = None


def python_blocks(path: Path) -> list[Block]:
    """The ``python`` blocks of a Markdown page, with their marks."""
    lines = path.read_text().splitlines()
    blocks, i = [], 0
    while i < len(lines):
        fence = _FENCE.match(lines[i])
        if not fence:
            i += 1
            continue
        start = i
        i += 1
        while i < len(lines) and not lines[i].startswith("```"):
            i += 1
        if fence.group(1) == "python":
            mark = _MARK.match(lines[start - 1].strip()) if start > 0 else None
            blocks.append(Block(
                page=path.name, line=start + 1, source="\n".join(lines[start + 1:i]) + "\n",
                slow=bool(mark) and mark.group(1) == "slow",
                skip=mark.group("reason") if mark and mark.group("reason") else None))
        i += 1  # past the closing fence
    return blocks


def _cases():
    for path in PAGES:
        blocks = python_blocks(path)
        for k, block in enumerate(blocks):
            marks = [pytest.mark.slow] if block.slow else []
            if block.skip:
                marks.append(pytest.mark.skip(reason=block.skip))
            yield pytest.param(blocks[:k], block, marks=marks, id=f"{block.page}:{block.line}")


class SlowBlock(Exception):
    """A block without the slow mark ran past FAST_LIMIT_S."""


def _run(block: Block, namespace: dict, folder: Path):
    # from a real file, as a reader would run it: numba caches a jitted function (the laws'
    # slip kernels) only when its source file exists, and tracebacks show the lines
    path = folder / f"{Path(block.page).stem}_{block.line}.py"
    path.write_text(block.source)
    code = compile(block.source, str(path), "exec")
    exec(code, namespace)  # noqa: S102 -- the documentation's own examples


@contextlib.contextmanager
def _time_limit(seconds: float | None, running: list):
    """Raise SlowBlock in the block that is still running after ``seconds`` (None: no
    limit; so is a platform without SIGALRM)."""
    if seconds is None or not hasattr(signal, "SIGALRM"):
        yield
        return

    def expire(signum, frame):
        block = running[-1]
        raise SlowBlock(f"{block.page}:{block.line} ran past {seconds} s: mark it with "
                        "<!-- slow --> on the line before its fence, or make it smaller")

    previous = signal.signal(signal.SIGALRM, expire)
    signal.setitimer(signal.ITIMER_REAL, seconds)
    try:
        yield
    finally:
        signal.setitimer(signal.ITIMER_REAL, 0)
        signal.signal(signal.SIGALRM, previous)


@pytest.mark.parametrize("earlier, block", list(_cases()))
def test_doc_block_runs(earlier, block, tmp_path, monkeypatch):
    """Catches a documented example that no longer runs against the library (a renamed
    function, a changed signature, a name the page never defines)."""
    monkeypatch.chdir(tmp_path)
    monkeypatch.setenv("MPLBACKEND", "Agg")
    # a registered module: dataclasses and pickle look classes up through sys.modules
    name = f"docs_{Path(block.page).stem}_{block.line}"
    module = types.ModuleType(name)
    monkeypatch.setitem(sys.modules, name, module)
    todo = [b for b in earlier if not b.skip and (block.slow or not b.slow)] + [block]
    running = []
    with _time_limit(None if block.slow else FAST_LIMIT_S, running):
        for b in todo:
            running.append(b)
            _run(b, module.__dict__, tmp_path)


def test_marks_are_parsed():
    """Catches a mark that the parser misreads, so that a slow block would run in the
    default suite or a skipped one would run at all."""
    page = ROOT / "tests" / "_marks.md"
    text = ("```python\nfast = 1\n```\n\n<!-- slow -->\n```python\nslow = 1\n```\n"
            "<!-- skip: needs a cluster -->\n```python\nskip = 1\n```\n```bash\nls\n```\n")
    try:
        page.write_text(text)
        blocks = python_blocks(page)
    finally:
        page.unlink()
    assert [(b.line, b.slow, b.skip) for b in blocks] == [
        (1, False, None), (6, True, None), (10, False, "needs a cluster")]
    assert blocks[1].source == "slow = 1\n"


# ---------------------------------------------------------------------------------- the site

@pytest.fixture(scope="module")
def site(tmp_path_factory):
    """The site built as ``.ci/run`` builds it."""
    pytest.importorskip("mkdocs")
    out = tmp_path_factory.mktemp("site")
    run = subprocess.run([sys.executable, "-m", "mkdocs", "build", "--strict", "-d", str(out)],
                         cwd=ROOT, capture_output=True, text=True, timeout=300)
    assert run.returncode == 0, run.stderr
    return out


def _text(html: str) -> str:
    return re.sub(r"\s+", " ", re.sub(r"<[^>]+>", " ", html)).replace("&quot;", '"')


def _rendered_defaults(site: Path, anchor: str) -> dict[str, str]:
    """``name -> default`` of the parameter table right after ``id="anchor"``."""
    html = (site / "api" / "index.html").read_text()
    start = html.index(f'id="{anchor}"')
    # up to the next documented object
    end = html.find('class="doc doc-heading"', start + len(anchor) + 20)
    text = _text(html[start:end])
    return dict(re.findall(r"(\w+) \( [^()]*?, default: (\S+) \)", text))


def test_api_page_shows_the_signature_defaults(site):
    """Catches grouped docstring parameters (``L, W, H : float``): the numpy parser gives
    every name of a group the first name's default, so W rendered as 1.0, mu_k as 0.38."""
    assert _rendered_defaults(site, "skfric.params.Geometry") == {
        "L": "1.0", "W": "2.0", "H": "1.0", "dx": "0.1"}
    law = _rendered_defaults(site, "laws.amontons.VelocityWeakening")
    assert law == {"mu_s": "0.38", "mu_k": "0.1", "v_c": "0.00034", "v_e": "0.0"}
    preset = _rendered_defaults(site, "skfric.presets.preset")
    assert (preset["W"], preset["dx"], preset["stop_after_events"]) == ("2.0", "0.1", "None")


def _documented_modules() -> list[str]:
    return re.findall(r"^::: (\S+)", (ROOT / "docs" / "api.md").read_text(), flags=re.M)


def _same(a, b) -> bool:
    """Two defaults as source text, equal as literals where both are literals."""
    try:
        return ast.literal_eval(str(a)) == ast.literal_eval(str(b))
    except (ValueError, SyntaxError):
        return str(a) == str(b)


def test_every_documented_default_is_the_signature_default():
    """Catches any docstring of the API page that would render a default other than the
    signature's: a group of names with different defaults, or a set of choices whose first
    entry (rendered as the default) is not the default."""
    griffe = pytest.importorskip("griffe")
    wrong = []

    def visit(obj):
        if obj.is_alias:
            return
        for member in obj.members.values():
            visit(member)
        if not obj.docstring or not (obj.is_function or obj.is_class):
            return
        signature = {p.name: p.default for p in obj.parameters}
        for section in obj.docstring.parse("numpy"):
            if section.kind.value != "parameters":
                continue
            for p in section.value:
                if p.default is not None and p.name in signature \
                        and not _same(p.default, signature[p.name]):
                    wrong.append(f"{obj.path}: {p.name} renders {p.default}, "
                                 f"the signature says {signature[p.name]}")

    for name in _documented_modules():
        visit(griffe.load(name, search_paths=[str(ROOT)], docstring_parser="numpy"))
    assert not wrong, "\n".join(wrong)


def test_site_loads_nothing_from_another_host(site):
    """Catches MathJax (or highlight.js, or a stylesheet) loaded from a CDN: the pages with
    math would show raw TeX offline."""
    model = (site / "model" / "index.html").read_text()
    assert 'class="arithmatex"' in model  # the page has math
    for page in site.rglob("*.html"):
        html = page.read_text()
        scripts = re.findall(r"<script[^>]*\bsrc=\"([^\"]+)\"", html)
        sheets = re.findall(r"<link[^>]*rel=\"stylesheet\"[^>]*href=\"([^\"]+)\"", html)
        sheets += re.findall(r"<link[^>]*href=\"([^\"]+\.css)\"", html)
        external = [u for u in scripts + sheets if re.match(r"(https?:)?//", u)]
        assert not external, f"{page.relative_to(site)}: {external}"
    mathjax = re.findall(r"<script[^>]*\bsrc=\"([^\"]*tex-mml-chtml\.js)\"", model)
    assert mathjax, "the math page loads no MathJax"
    script = (site / "model" / mathjax[0]).resolve()
    assert script.is_file() and script.stat().st_size > 500_000
    fonts = script.parent / "output" / "chtml" / "fonts" / "woff-v2"
    assert (fonts / "MathJax_Main-Regular.woff").is_file()


def test_time_limit_stops_an_unmarked_slow_block():
    """Catches a time limit that never fires, so that an unmarked full simulation would sit
    in the default suite for minutes."""
    import time

    block = Block(page="page.md", line=3, source="")
    start = time.perf_counter()
    with pytest.raises(SlowBlock, match="page.md:3 ran past 0.2 s"):
        with _time_limit(0.2, [block]):
            while time.perf_counter() - start < 5:
                sum(range(1000))
    assert time.perf_counter() - start < 2
