"""A value glued into a notebook page for the book's ``{glue}`` roles: myst-nb's protocol, without myst-nb in the kernel.

``myst_nb.glue`` imports nbformat, and with it jsonschema's format checkers, of
which ``rfc3987_syntax`` compiles a grammar on import: about 2.5 s in every kernel
of the build before the first value is glued. The protocol itself is a display
call (myst-nb 1.x: the value's mime bundle under keys prefixed
:data:`GLUE_PREFIX` when it is not displayed, and ``scrapbook`` metadata naming
it), and :func:`glue` makes exactly that call; ``tests/test_study.py`` checks it
against myst-nb's on the same values.
"""

from __future__ import annotations

from IPython.core.formatters import format_display_data
from IPython.display import display as ipy_display

__all__ = ["GLUE_PREFIX", "glue"]

#: The prefix of the mime types of a value glued without being displayed (myst-nb's and papermill's).
GLUE_PREFIX = "application/papermill.record/"


def glue(name: str, variable, display: bool = True) -> None:
    """Glue ``variable``'s display under ``name`` for the page's glue roles and directives; shown in the cell too if ``display``."""
    mimebundle, metadata = format_display_data(variable)
    prefix = "" if display else GLUE_PREFIX
    metadata["scrapbook"] = {"name": name, "mime_prefix": prefix}
    ipy_display({prefix + key: value for key, value in mimebundle.items()}, raw=True, metadata=metadata)
