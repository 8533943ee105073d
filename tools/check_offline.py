"""Check that a built HTML book loads nothing from outside itself.

Every ``<script src>``, ``<link href>`` (stylesheets, fonts, preloads, icons),
``<img src>``, ``<iframe src>`` and every ``url(...)`` or ``@import`` in the
pages and their CSS must be relative, and MathJax must come from the book's
own ``_static``. Plain hyperlinks (``<a href>``) may point anywhere: following
one is the reader's choice, not something the page loads.

    python tools/check_offline.py book/_build/html
"""

from __future__ import annotations

import multiprocessing
import re
import sys
from html.parser import HTMLParser
from pathlib import Path

EXTERNAL = re.compile(r"^\s*(https?:)?//", re.IGNORECASE)
CSS_URL = re.compile(r"""(?:url\(\s*['"]?|@import\s+['"])([^'")\s]+)""", re.IGNORECASE)
LOADING = {"script": "src", "link": "href", "img": "src", "iframe": "src", "source": "src", "video": "src", "audio": "src"}


class _Loads(HTMLParser):
    def __init__(self):
        super().__init__()
        self.loads: list[tuple[str, str]] = []
        self.inline: list[str] = []
        self._in_style = False

    def handle_starttag(self, tag, attrs):
        attrs = dict(attrs)
        if tag in LOADING and attrs.get(LOADING[tag]):
            self.loads.append((tag, attrs[LOADING[tag]]))
        if attrs.get("style"):
            self.inline.append(attrs["style"])
        self._in_style = tag == "style"

    def handle_endtag(self, tag):
        if tag == "style":
            self._in_style = False

    def handle_data(self, data):
        if self._in_style:
            self.inline.append(data)


def _page_loads(page: Path, html_dir: Path) -> list[str]:
    """The external resources one page would load (its tags and its inline styles)."""
    parser = _Loads()
    parser.feed(page.read_text(encoding="utf-8"))
    rel = page.relative_to(html_dir)
    problems = [f"{rel}: <{tag}> loads {url}" for tag, url in parser.loads if EXTERNAL.match(url)]
    for css in parser.inline:
        problems += [f"{rel}: inline style loads {url}" for url in CSS_URL.findall(css) if EXTERNAL.match(url)]
    return problems


def external_loads(html_dir: Path, processes: int = 2) -> list[str]:
    """Every external resource a page or stylesheet under ``html_dir`` would load (the pages parsed in ``processes``)."""
    pages = sorted(html_dir.rglob("*.html"), key=lambda page: -page.stat().st_size)  # the largest first: none is parsed alone at the end
    with multiprocessing.get_context("fork").Pool(processes) as pool:
        found = dict(zip(pages, pool.starmap(_page_loads, [(page, html_dir) for page in pages], chunksize=1)))
    problems = [problem for page in sorted(found) for problem in found[page]]  # reported in the pages' order, as one by one
    for sheet in sorted(html_dir.rglob("*.css")):
        text = sheet.read_text(encoding="utf-8", errors="replace")
        problems += [f"{sheet.relative_to(html_dir)}: loads {url}" for url in CSS_URL.findall(text) if EXTERNAL.match(url)]
    return problems


def mathjax_is_bundled(html_dir: Path) -> bool:
    """MathJax is referenced from the book's own ``_static`` and the file is there."""
    pages = [p.read_text(encoding="utf-8") for p in html_dir.rglob("*.html")]
    referenced = any(re.search(r'src="[^"]*_static/mathjax/tex-chtml\.js(\?[^"]*)?"', page) for page in pages)
    return referenced and (html_dir / "_static" / "mathjax" / "tex-chtml.js").is_file()


def main(argv: list[str]) -> int:
    html_dir = Path(argv[0] if argv else "book/_build/html")
    if not html_dir.is_dir():
        print(f"{html_dir} is not a built book", file=sys.stderr)
        return 2
    problems = external_loads(html_dir)
    if not mathjax_is_bundled(html_dir):
        problems.append("MathJax is not loaded from the book's own _static/mathjax")
    for problem in problems:
        print(problem, file=sys.stderr)
    if not problems:
        print(f"{html_dir}: loads nothing from outside; MathJax bundled")
    return 1 if problems else 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
