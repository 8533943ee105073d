"""The book's own Sphinx extension.

- Directive ``acsr-api``: the API reference of every ``acsr_core`` module. It
  lists the package's modules at build time (``pkgutil``) and documents each
  with ``automodule``, so a module added later appears with no edit here.
- Offline: Jupyter Book 1 always loads ``sphinx_thebe``, which writes a
  ``https://unpkg.com`` script address into every page. The book has no live
  kernels (launch buttons are off), so its hooks and its stylesheet are
  removed and no page refers to anything outside the book.
"""

import importlib
import pkgutil

from sphinx.util.docutils import SphinxDirective


class AcsrApi(SphinxDirective):
    def run(self):
        package = importlib.import_module("acsr_core")
        lines = []
        for module in sorted(pkgutil.iter_modules(package.__path__), key=lambda m: m.name):
            name = f"{package.__name__}.{module.name}"
            lines += [f"``{name}``", "-" * (len(name) + 4), "", f".. automodule:: {name}", "   :members:", ""]
        return self.parse_text_to_nodes("\n".join(lines), allow_section_headings=True)


def _disconnect(app, module: str) -> None:
    """Remove every event listener that ``module`` registered."""
    for listeners in app.events.listeners.values():
        listeners[:] = [lst for lst in listeners if getattr(lst.handler, "__module__", "") != module]


def setup(app):
    app.add_directive("acsr-api", AcsrApi)
    _disconnect(app, "sphinx_thebe")
    # its stylesheet is registered at set-up; with its static path gone it would be a dead link
    app.registry.css_files[:] = [(name, attrs) for name, attrs in app.registry.css_files if name != "sphinx-thebe.css"]
    return {"parallel_read_safe": True, "parallel_write_safe": True}
