"""The book's own Sphinx extension.

- Directive ``acsr-ledger``: the reproduction ledger. Its table is made when
  the documents are resolved, after every chapter has been executed and has
  written ``results/`` (also when Sphinx reads in parallel), by
  :func:`acsr_core.study.ledger.ledger`; this extension writes the table to
  ``results/claims.csv``.
- Directive ``acsr-api PAGE``: one page of the API reference of the
  ``acsr_core`` modules, in the order the paper applies them
  (:data:`API_PAGES`). It lists the package's modules at build time
  (``pkgutil``, the ``study`` subpackage included) and documents each with
  ``automodule``, so a module added later appears (on the last page) with no
  edit here.
- Directive ``acsr-summary`` (the first page): what holds, as a figure of every
  claim (ours against the paper's number, coloured by status) and three
  sentences (:func:`acsr_core.study.tables.summary_sentences`). Like the ledger
  it is made after every chapter ran: its figure in a process forked when the
  reading ends, while the main process resolves the other pages.
- Directive ``acsr-results``: the results contract, one row per file of the
  registry (:data:`acsr_core.study.tables.TABLES`, ``MODELS``) with the first
  line of its function's docstring, the chapters that write it (found in the
  notebooks' code), its columns and a download link.
- Directive ``acsr-parameters``: every chapter's ``parameters`` cell as one
  table (``tools/run_chapter.py`` reads the cells).
- Downloads: when the HTML build finishes, ``results/`` (tables and models;
  not the screenshots or the reruns) is copied to ``_build/html/results/``, so
  the links of each chapter's "Files this chapter wrote" work offline.
- Offline: Jupyter Book 1 always loads ``sphinx_thebe``, which writes a
  ``https://unpkg.com`` script address into every page. The book has no live
  kernels (launch buttons are off), so its hooks and its stylesheet are
  removed and no page refers to anything outside the book.
"""

import importlib
import importlib.util
import multiprocessing
import pkgutil
import re
import shutil
import sys
from pathlib import Path

from docutils import nodes
from sphinx.errors import ExtensionError
from sphinx.util.docutils import SphinxDirective


class ledger_table(nodes.General, nodes.Element):
    """Placeholder for the ledger, replaced in ``doctree-resolved``."""


class AcsrLedger(SphinxDirective):
    def run(self):
        return [ledger_table()]


_COLOURS = {"reproduced": "#c8e6c9", "reproduced qualitatively": "#fff3c4", "not reproduced": "#ffcdd2",
            "calibration input": "#d6e4f0", "inconsistent in the paper": "#e0e0e0"}
_WIDTHS = {"claim": "28%", "paper": "10%", "ours": "19%", "status": "14%", "why": "29%"}


def _ledger_html(claims) -> str:
    import html

    counts = claims.status.value_counts()
    summary = ", ".join(f"<b>{counts.get(k, 0)}</b> {k}" for k in _COLOURS)
    head = "".join(f'<th style="width:{w}; text-align:left">{c}</th>' for c, w in _WIDTHS.items())
    rows = []
    for _, c in claims.iterrows():
        cells = [f"{c['id']} ({c['section']}): {c['claim']}", c["paper_value"], c["reproduced_value"], c["status"], c["note"]]
        tds = [f"<td>{html.escape(str(v))}</td>" for v in cells]
        tds[3] = f'<td style="background-color:{_COLOURS[c["status"]]}">{html.escape(c["status"])}</td>'
        rows.append("<tr>" + "".join(tds) + "</tr>")
    return (
        f"<p>Of the {len(claims)} claims: {summary}.</p>"
        '<table class="table acsr-ledger" style="table-layout:fixed; width:100%; font-size:0.82em">'
        f"<thead><tr>{head}</tr></thead><tbody>{''.join(rows)}</tbody></table>"
    )


def _render_ledger(app, doctree, docname):
    placeholders = list(doctree.findall(ledger_table))
    if not placeholders:
        return
    from acsr_core.data import paper_table
    from acsr_core.study import io, ledger

    try:
        claims = ledger.ledger(paper_table("claims"), io.results_dir())
    except FileNotFoundError as error:
        raise ExtensionError(f"the ledger needs the chapters' results: {error}") from error
    io.write_table(claims, "claims")
    for node in placeholders:
        node.replace_self(nodes.raw("", _ledger_html(claims), format="html"))


#: The API reference, one page per layer, in the order the paper applies them: the model, the reduction, the
#: controller, the sensors (then beyond the paper, the numerics, and the study layer). Modules not listed follow on
#: the last page, by name. One page each, so that Sphinx reads them in parallel.
API_PAGES = {
    "model": ("parameters", "data", "structure", "numbering", "coupled", "updating"),
    "reduction": ("decoupling", "balancing", "modal", "fidelity"),
    "control": ("factorization", "rejection", "closedloop", "pipeline", "openloop", "sensors", "calibration"),
    "beyond": ("robustness", "simulation", "search", "reductions", "controller_reduction", "reduction_for_control",
               "hhc", "controllers", "comparison"),
    "numerics": ("units", "signals", "frequency"),
    "study": ("study", "study.context", "study.tables", "study.ledger", "study.health", "study.io", "study.plots", "study.glue"),
}


def api_modules(page: str) -> list[str]:
    """The modules of ``acsr_core`` (``study`` included) on an API page of :data:`API_PAGES`; the last page also has the unlisted ones."""
    if page not in API_PAGES:
        raise ExtensionError(f"acsr-api: unknown page {page!r}; the pages are {', '.join(API_PAGES)}")
    package = importlib.import_module("acsr_core")
    prefix = f"{package.__name__}."
    found = [m.name.removeprefix(prefix) for m in pkgutil.walk_packages(package.__path__, prefix)]
    found = {name for name in found if not name.split(".")[-1].startswith("_")}
    listed = [name for names in API_PAGES.values() for name in names]
    if missing := sorted(set(listed) - found):
        raise ExtensionError(f"acsr-api: API_PAGES lists modules that do not exist: {', '.join(missing)}")
    names = list(API_PAGES[page]) + (sorted(found - set(listed)) if page == list(API_PAGES)[-1] else [])
    return [f"acsr_core.{name}" for name in names]


class AcsrApi(SphinxDirective):
    required_arguments = 1  # the page of API_PAGES

    def run(self):
        lines = []
        for name in api_modules(self.arguments[0]):  # the page is MyST: autodoc's output is reStructuredText, parsed as such by eval-rst
            package = importlib.util.find_spec(name).submodule_search_locations is not None  # its members are documented in their modules
            lines += [f"## `{name}`", "", "```{eval-rst}", f".. automodule:: {name}", *([] if package else ["   :members:"]), "```", ""]
        return self.parse_text_to_nodes("\n".join(lines), allow_section_headings=True)


def _plain_attribute_docs(app, what, name, obj, options, lines):
    """Undo napoleon's reading of a constant's or property's first line ``Cabin (m): length, ...`` as ``type: description``.

    Napoleon splits the first line of an attribute docstring at its first
    colon and turns the part before it into a ``:type:`` field; our ``#:``
    comments are sentences. Runs after napoleon: the ``:type:`` line goes and
    its text is put back in front of the sentence.
    """
    if what not in ("data", "attribute", "property"):
        return
    typed = [i for i, line in enumerate(lines) if line.startswith(":type: ")]
    first = next((i for i, line in enumerate(lines) if line.strip()), None)
    if typed and first is not None and first < typed[0]:
        head = lines.pop(typed[0])[len(":type: "):]
        lines[first] = f"{head}: {lines[first].lstrip()}"


def _disconnect(app, module: str) -> None:
    """Remove every event listener that ``module`` registered."""
    for listeners in app.events.listeners.values():
        listeners[:] = [lst for lst in listeners if getattr(lst.handler, "__module__", "") != module]


def _declare_parallel_safe(app, config):
    """Jupyter Book's own extensions that leave Sphinx to guess are safe to read and write in parallel."""
    for name in ("sphinx_multitoc_numbering", "sphinx-mathjax-offline", "sphinx_jupyterbook_latex"):
        extension = app.extensions.get(name)
        if extension is not None and extension.parallel_read_safe is None:
            extension.parallel_read_safe = extension.parallel_write_safe = True


# --- The reader's pages: what holds, the results files, the parameters --------------------------------------------

BOOK = Path(__file__).resolve().parent.parent
NOTEBOOKS = BOOK.parent / "notebooks"


class summary_block(nodes.General, nodes.Element):
    """Placeholder for the first page's summary, replaced in ``doctree-resolved``."""


class results_table(nodes.General, nodes.Element):
    """Placeholder for the results contract, replaced in ``doctree-resolved``."""


class AcsrSummary(SphinxDirective):
    def run(self):
        self.env.metadata[self.env.docname]["acsr-summary"] = True  # merged from parallel readers with the metadata
        return [summary_block()]


class AcsrResults(SphinxDirective):
    def run(self):
        return [results_table()]


def _claims():
    from acsr_core.data import paper_table
    from acsr_core.study import io, ledger

    try:
        return ledger.ledger(paper_table("claims"), io.results_dir())
    except FileNotFoundError as error:
        raise ExtensionError(f"the first page needs the chapters' results: {error}") from error


def _summary_html(claims, ledger_uri: str) -> str:
    import base64
    import html
    import io as bytes_io

    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from acsr_core.study import ledger, plots, tables

    numbers = tables.claim_numbers(claims)
    fig = plots.claims_overview(numbers, (ledger.TOLERANCE, ledger.QUALITATIVE_TOLERANCE))
    buffer = bytes_io.BytesIO()
    fig.savefig(buffer, format="png", dpi=110, bbox_inches="tight", metadata={"Software": None})
    plt.close(fig)
    counts = claims.status.value_counts()
    alt = (f"Dot chart of the paper's {len(claims)} claims, predictions above and calibration inputs below: for each claim that is "
           f"a number, our value divided by the paper's on a log scale, with bands at 10 and 25 percent; claims that are statements "
           f"in a column of their own. Colour gives the status: " + ", ".join(f"{counts.get(k, 0)} {k}" for k in plots.STATUS_COLOURS) + ".")
    caption = (f"Every claim of the paper, ours against the paper's number, coloured by the ledger's status (the "
               f'<a href="{ledger_uri}">ledger</a> has each row in words).')
    image = base64.b64encode(buffer.getvalue()).decode()
    sentences = " ".join(html.escape(s) for s in tables.summary_sentences(claims))
    return (f'<figure class="acsr-summary"><img src="data:image/png;base64,{image}" alt="{html.escape(alt)}" style="max-width:100%">'
            f"<figcaption><p>{caption}</p></figcaption></figure><p class=\"acsr-holds\">{sentences}</p>")


def _summary_process(send, ledger_uri: str) -> None:
    try:
        send.send((None, _summary_html(_claims(), ledger_uri)))
    except Exception as error:  # handed to the main process, which raises it
        send.send((f"{type(error).__name__}: {error}", None))


def _start_summaries(app, env):
    """At the end of reading, make each summary in a forked process: its figure takes seconds, and the main
    process, which resolves every page before it is written, resolves the others meanwhile."""
    if app.builder.format != "html":
        return
    context = multiprocessing.get_context("fork")
    for docname in sorted(d for d, meta in env.metadata.items() if meta.get("acsr-summary")):
        receive, send = context.Pipe(duplex=False)
        process = context.Process(target=_summary_process, args=(send, app.builder.get_relative_uri(docname, "ledger")))
        process.start()
        send.close()
        _SUMMARIES[docname] = (process, receive)


#: The summaries being made (:func:`_start_summaries`): docname -> (process, receiving end of its pipe).
_SUMMARIES: dict = {}


def _stop_summaries(app, exception):
    """A summary of a page that was not written is not waited for."""
    while _SUMMARIES:
        process, receive = _SUMMARIES.popitem()[1]
        process.kill()
        process.join()
        receive.close()


def _render_summary(app, doctree, docname):
    placeholders = list(doctree.findall(summary_block))
    if not placeholders:
        return
    if docname in _SUMMARIES:
        process, receive = _SUMMARIES.pop(docname)
        error, text = receive.recv()
        process.join()
        if error:
            raise ExtensionError(f"the summary of {docname} failed: {error}")
    else:
        text = _summary_html(_claims(), app.builder.get_relative_uri(docname, "ledger"))
    for node in placeholders:
        node.replace_self(nodes.raw("", text, format="html"))


def _writers() -> dict:
    """Results name -> the chapters (notebook stems) whose code publishes it."""
    import json

    found: dict = {}
    calls = re.compile(r"""publish(?:_model)?\(\s*["'](\w+)["']|publish_(modal_model)\(""")
    for path in sorted(NOTEBOOKS.glob("*.ipynb")):
        code = "\n".join("".join(c["source"]) for c in json.loads(path.read_text())["cells"] if c["cell_type"] == "code")
        for match in calls.finditer(code):
            found.setdefault(match.group(1) or match.group(2), []).append(path.stem)
    return {name: sorted(set(stems)) for name, stems in found.items()}


#: What the exported models are (their functions are private and say how, not what).
_MODEL_NOTES = {
    "full_plant": "The 52-state coupled plant of Eq. 1: inputs w, u39, u48, u46, u37; outputs z0..z64 (nondimensional).",
    "controller": "A set's controller u = K y at its order (positive feedback, Eq. 10), with its order and sensor nodes.",
    "modal_model": "The fuselage's 20 elastic modes: frequencies, damping, mode shapes at every node and DOF, and their modal state space.",
}


def _results_html(app, docname) -> str:
    import html

    import pandas as pd

    from acsr_core.study import SETS, io, tables

    results, writers = io.results_dir(), _writers()

    def chapters(name):
        links = [f'<a href="{app.builder.get_relative_uri(docname, f"notebooks/{stem}")}">{stem}</a>' for stem in writers.get(name, [])]
        return ", ".join(links) or "the book build (ledger page)" if name == "claims" else ", ".join(links)

    def files(name, suffixes):
        try:
            stems = [tables.file_name(name)]
        except ValueError:  # a per-set table
            stems = [tables.file_name(name, k) for k in SETS]
        return [f"{stem}{suffix}" for stem in stems for suffix in suffixes]

    rows = [(name, function.__doc__.strip().splitlines()[0], files(name, [".csv"])) for name, function in tables.TABLES.items()]
    rows.append(("claims", "The ledger: every claim of the paper judged (acsr_core.study.ledger.ledger).", ["claims.csv"]))
    rows += [(name, _MODEL_NOTES.get(name, ""), [f"models/{f}" for f in files(name, [".csv"] * (name == "modal_model") + [".npz", ".mat"])])
             for name in tables.MODELS]
    prefix = "../" * docname.count("/")
    body = []
    for name, what, names in rows:
        links, columns = [], ""
        for f in names:
            path = results / f
            links.append(f'<a class="acsr-download" href="{prefix}results/{f}" download><code>{f}</code></a>' if path.is_file()
                         else f"<code>{f}</code> (not written by this build)")
            if not columns and path.suffix == ".csv" and path.is_file():
                columns = ", ".join(pd.read_csv(path, nrows=0).columns)
        body.append(f"<tr><td>{'<br>'.join(links)}</td><td>{html.escape(what)}</td><td>{chapters(name)}</td>"
                    f"<td style=\"font-size:0.85em\">{html.escape(columns)}</td></tr>")
    return ('<table class="table acsr-results" style="font-size:0.85em"><thead><tr><th>file (download)</th><th>what it holds</th>'
            f"<th>written by</th><th>columns</th></tr></thead><tbody>{''.join(body)}</tbody></table>")


def _render_results(app, doctree, docname):
    placeholders = list(doctree.findall(results_table))
    if placeholders:
        text = _results_html(app, docname)
        for node in placeholders:
            node.replace_self(nodes.raw("", text, format="html"))


class AcsrParameters(SphinxDirective):
    """Every chapter's ``parameters`` cell as one table (the notebooks in the book's table of contents order)."""

    def run(self):
        import nbformat

        sys.path.insert(0, str(BOOK.parent / "tools"))
        import run_chapter

        lines = ["| chapter | parameter | default | what it sets |", "| --- | --- | --- | --- |"]
        for path in sorted(NOTEBOOKS.glob("*.ipynb")):
            self.env.note_dependency(str(path))
            for k, p in enumerate(run_chapter.parameters(nbformat.read(path, as_version=4))):
                cell = f"{{doc}}`{path.stem} <notebooks/{path.stem}>`" if k == 0 else ""
                default = p.default.replace("|", "\\|")
                lines.append(f"| {cell} | `{p.name}` | `{default}` | {p.comment.replace('|', '/')} |")
        return self.parse_text_to_nodes("\n".join(lines))


def _copy_results(app, exception):
    """Copy ``results/`` (not its screenshots or reruns) into the HTML output, where the chapters' download links point."""
    if exception is not None or app.builder.format != "html":
        return
    from acsr_core.study import io

    shutil.copytree(io.results_dir(), Path(app.outdir) / "results", dirs_exist_ok=True,
                    ignore=shutil.ignore_patterns("screenshots", "runs", ".*"))


def setup(app):
    app.add_directive("acsr-summary", AcsrSummary)
    app.add_directive("acsr-results", AcsrResults)
    app.add_directive("acsr-parameters", AcsrParameters)
    for node in (summary_block, results_table):
        app.add_node(node, html=(lambda self, node: None, lambda self, node: None))
    app.connect("env-updated", _start_summaries)
    app.connect("doctree-resolved", _render_summary)
    app.connect("doctree-resolved", _render_results)
    app.connect("build-finished", _copy_results)
    app.connect("build-finished", _stop_summaries)
    app.add_directive("acsr-api", AcsrApi)
    app.add_directive("acsr-ledger", AcsrLedger)
    app.add_node(ledger_table, html=(lambda self, node: None, lambda self, node: None))
    app.connect("doctree-resolved", _render_ledger)
    app.connect("config-inited", _declare_parallel_safe)
    app.connect("autodoc-process-docstring", _plain_attribute_docs, priority=600)  # after napoleon (500)
    _disconnect(app, "sphinx_thebe")
    # its stylesheet is registered at set-up; with its static path gone it would be a dead link
    app.registry.css_files[:] = [(name, attrs) for name, attrs in app.registry.css_files if name != "sphinx-thebe.css"]
    return {"parallel_read_safe": True, "parallel_write_safe": True}
