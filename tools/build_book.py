"""``jupyter-book`` with Sphinx reading the pages in parallel: ``python tools/build_book.py build book ...``.

Jupyter Book 1's command line has no ``-j``; this runs that same command line
with its ``build_sphinx`` given ``jobs`` worker processes (``$BOOK_JOBS``,
default 2), so the notebooks execute two at a time. Every option of
``jupyter-book build`` (``--all -W -n --keep-going``) means what it means there.
"""

import functools
import os
import sys

import jupyter_book.sphinx

# jupyter_book.cli.main imports build_sphinx inside its build command, so the patched one is used
jupyter_book.sphinx.build_sphinx = functools.partial(jupyter_book.sphinx.build_sphinx, jobs=int(os.environ.get("BOOK_JOBS", "2")))

from jupyter_book.cli.main import main  # noqa: E402

if __name__ == "__main__":
    sys.argv[0] = "jupyter-book"
    sys.exit(main())
