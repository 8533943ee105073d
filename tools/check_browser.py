"""Open every page of the built book in headless Chromium and check that it renders offline.

The book is served from 127.0.0.1; every request to any other host is blocked
(and counted as a failure). For each page: no failed request, no console
error, no page error, every equation typeset by MathJax, every image loaded
(``naturalWidth > 0``) and described (alt text that is not just its file
name, or a figure caption), every download link (a link within the book to a
file that is not a page) answered, and every chapter ending with the files it
wrote ("Files this chapter wrote"). A full-page screenshot of each page is saved under
``results/screenshots/``. The browser is Debian's ``chromium`` (``apt-get
install chromium``), driven by Playwright; no browser is downloaded.

    python tools/check_browser.py [book/_build/html] [--chromium /usr/bin/chromium]
"""

from __future__ import annotations

import argparse
import functools
import http.server
import os
import sys
import threading
from pathlib import Path
from urllib.parse import urlparse

from playwright.sync_api import TimeoutError as PlaywrightTimeout
from playwright.sync_api import sync_playwright

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))
from acsr_core.study.io import results_dir  # noqa: E402

#: Flags for a headless Chromium on a machine without network or GPU, run as root.
CHROMIUM_ARGS = [
    "--no-sandbox",
    "--disable-gpu",
    "--disable-quic",
    "--no-first-run",
    "--disable-background-networking",
    "--disable-component-update",
    "--disable-sync",
]

#: Counts in the page: equations Sphinx wrote, equations MathJax typeset, images and broken images.
PAGE_STATE = r"""() => ({
  math: document.querySelectorAll('.math').length,
  typeset: document.querySelectorAll('.math mjx-container, mjx-container.MathJax').length,
  errors: document.querySelectorAll('mjx-merror').length,
  images: document.images.length,
  broken: Array.from(document.images).filter(i => !(i.complete && i.naturalWidth > 0)).map(i => i.src),
  undescribed: Array.from(document.images).filter(i => {
    const alt = (i.getAttribute('alt') || '').trim();
    const file = (i.getAttribute('src') || '').split('/').pop();
    const described = alt && !/\.(png|jpe?g|svg|gif|webp)$/i.test(alt) && !(file && alt.endsWith(file));
    const caption = i.closest('figure') && i.closest('figure').querySelector('figcaption');
    return !described && !(caption && caption.textContent.trim());
  }).map(i => i.src),
  downloads: Array.from(document.querySelectorAll('a[href]')).map(a => a.href.split('#')[0].split('?')[0])
    .filter(h => h.startsWith(location.origin) && !h.endsWith('/') && !h.endsWith('.html')),
  files_section: !!document.getElementById('files-this-chapter-wrote'),
})"""

#: Pages that are chapters, and so must end with the files they wrote.
CHAPTERS = "notebooks/"


class _Quiet(http.server.SimpleHTTPRequestHandler):
    def log_message(self, *args):
        pass


def serve(folder: Path) -> tuple[http.server.ThreadingHTTPServer, str]:
    """Serve ``folder`` on 127.0.0.1 at a free port, in a daemon thread."""
    handler = functools.partial(_Quiet, directory=str(folder))
    server = http.server.ThreadingHTTPServer(("127.0.0.1", 0), handler)
    threading.Thread(target=server.serve_forever, daemon=True).start()
    return server, f"http://127.0.0.1:{server.server_address[1]}"


def check_page(page, url: str, shot: Path, answered: dict | None = None) -> list[str]:
    """Load one page and return its problems (empty when it renders cleanly).

    ``answered`` caches the HTTP status of each download link across pages.
    """
    answered = {} if answered is None else answered
    problems: list[str] = []
    page.on("console", lambda msg: problems.append(f"console {msg.type}: {msg.text}") if msg.type == "error" else None)
    page.on("pageerror", lambda err: problems.append(f"page error: {err}"))
    page.on("requestfailed", lambda req: problems.append(f"failed request: {req.url} ({req.failure})"))
    pending = set()  # requests sent and not yet answered (or failed)
    page.on("request", lambda req: pending.add(req.url))
    for event in ("requestfinished", "requestfailed"):
        page.on(event, lambda req: pending.discard(req.url))
    page.goto(url, wait_until="load")
    try:
        page.wait_for_load_state("networkidle")  # also lets a redirect page (index.html) land
    except PlaywrightTimeout:  # Chromium sometimes never reports a long page idle: then every request must be answered
        if pending or page.evaluate("document.readyState") != "complete":
            problems.append(f"page not loaded after 30 s; requests unanswered: {sorted(pending) or 'none'}")
    state = page.evaluate(PAGE_STATE)
    if state["math"]:
        page.wait_for_function("() => window.MathJax && MathJax.startup && MathJax.startup.promise", timeout=30_000)
        page.evaluate("() => MathJax.startup.promise")
        state = page.evaluate(PAGE_STATE)
        if state["typeset"] < state["math"]:
            problems.append(f"MathJax typeset {state['typeset']} of {state['math']} equations")
        if state["errors"]:
            problems.append(f"MathJax reports {state['errors']} equation errors")
    problems += [f"image not loaded: {src}" for src in state["broken"]]
    problems += [f"image without alt text or caption: {src}" for src in state["undescribed"]]
    for link in sorted(set(state["downloads"])):
        if link not in answered:
            answered[link] = page.request.get(link).status
        if answered[link] != 200:
            problems.append(f"download link not served (HTTP {answered[link]}): {link}")
    if CHAPTERS in url and not state["files_section"]:
        problems.append('chapter without its "Files this chapter wrote" section')
    page.screenshot(path=str(shot), full_page=True, timeout=180_000)  # a long page on a loaded machine
    return problems


def main(argv: list[str]) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("html", nargs="?", default=str(ROOT / "book" / "_build" / "html"))
    parser.add_argument("--chromium", default=os.environ.get("CHROMIUM", "/usr/bin/chromium"))
    args = parser.parse_args(argv)
    html = Path(args.html)
    pages = sorted(p.relative_to(html).as_posix() for p in html.rglob("*.html") if "_static" not in p.parts)
    if not pages:
        print(f"no pages under {html}: build the book first (make book)", file=sys.stderr)
        return 2
    if not Path(args.chromium).is_file():
        print(f"no Chromium at {args.chromium}: apt-get install chromium", file=sys.stderr)
        return 2
    shots = results_dir() / "screenshots"
    shots.mkdir(parents=True, exist_ok=True)
    server, base = serve(html)
    failures, answered = {}, {}
    try:
        with sync_playwright() as pw:
            browser = pw.chromium.launch(executable_path=args.chromium, args=CHROMIUM_ARGS, headless=True)
            context = browser.new_context(viewport={"width": 1280, "height": 900}, service_workers="block")
            # everything not on our own server is refused, and so shows up as a failed request
            context.route("**/*", lambda route: route.continue_() if urlparse(route.request.url).hostname == "127.0.0.1"
                          else route.abort("blockedbyclient"))
            for name in pages:
                page = context.new_page()
                problems = check_page(page, f"{base}/{name}", shots / (name.replace("/", "__").removesuffix(".html") + ".png"), answered)
                page.close()
                status = "ok" if not problems else f"{len(problems)} problem(s)"
                print(f"{name}: {status}", flush=True)
                if problems:
                    failures[name] = problems
            browser.close()
    finally:
        server.shutdown()
    for name, problems in failures.items():
        for problem in problems:
            print(f"  {name}: {problem}", file=sys.stderr)
    print(f"{len(pages) - len(failures)} of {len(pages)} pages clean ({len(answered)} download links checked); screenshots in {shots}")
    return 1 if failures else 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
