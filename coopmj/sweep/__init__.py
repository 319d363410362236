"""Parameter sweeps: a base scenario plus axes (:mod:`.spec`), each point run in its own
process on a local pool or a Dask cluster and stored as it finishes (:mod:`.execute`), one
tidy table with a summary and a figure (:mod:`.summary`), the ``coopmj sweep`` command
(:mod:`.cli`)."""

from .spec import Point, Spec, SpecError, load_spec

__all__ = ["Point", "Spec", "SpecError", "load_spec"]
