"""Imported by the fork server of the page workers (:func:`book_cache.run`): :data:`warm_kernel.WARM`, imported once.

The workers are forked from that server, so they start warm for the price of one import, not
one each. Each still calls :func:`warm_kernel.warm` (which then finds nothing left to import).

The server is a ``python -c`` process in the project's folder, and Python 3.11's ignores the
``sys.path`` it is handed: this module is imported as ``tools.warm_server`` and puts its own
folder on the path for its siblings.
"""

import os
import sys

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))

import book_cache  # noqa: E402
import warm_kernel  # noqa: E402

warm_kernel.warm(warm_kernel.WARM, book_cache.THREADS)
