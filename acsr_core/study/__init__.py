"""The study layer: the paper's study on one model, its results tables, the ledger, the checks and the files.

On top of the algorithms (DESIGN.md, "Layers"): :class:`~acsr_core.study.context.Study` (one model and
what every chapter needs of it, computed once), :mod:`.tables` (one function
per results file), :mod:`.ledger` (the claims judged), :mod:`.health` (the
identities checked), :mod:`.io` (writing ``results/``), :mod:`.plots` and :mod:`.glue` (values into the pages).
Only this layer writes files.
"""

__all__ = ["SETS", "Study", "load"]


def __getattr__(name):
    """``SETS``, ``Study`` and ``load`` from :mod:`.context`, imported on first use: ``from acsr_core.study import io`` stays light."""
    if name in __all__:
        from . import context

        return getattr(context, name)
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
