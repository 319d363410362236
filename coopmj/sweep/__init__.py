"""Parameter sweeps: a base scenario plus axes (:mod:`.spec`), each point run in its own
process on a local pool or a Dask cluster and stored as it finishes (:mod:`.execute`), one
tidy table with a summary and a figure (:mod:`.summary`). The ``coopmj sweep`` command is
:mod:`coopmj.cli.sweep`."""

__all__ = ["Point", "Spec", "SpecError", "load_spec"]


def __getattr__(name: str):
    # Lazy: ``import coopmj.sweep`` stays cheap; .spec pulls in the scenario stack.
    if name in __all__:
        from . import spec

        return getattr(spec, name)
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
