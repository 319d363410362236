"""Figures of a run, one module per figure, drawn with matplotlib (imported only here, and
only by the drawing modules: :mod:`.formats` and this package's ``__init__`` stay light for
the command line).

- :mod:`.write`: :func:`~.write.write_figures`, every figure of a run into a folder.
- :mod:`.inputs`: :class:`~.inputs.FigureInputs`, what they need besides the time series.
- :mod:`.rundir`: the same inputs read back from a run directory (``coopmj plot``).
- :mod:`.style`: the per-robot colours, legends and colour bars, and saving.
- :mod:`.paths`, :mod:`.errors`, :mod:`.estimates`, :mod:`.convergence`, :mod:`.effort`,
  :mod:`.lyapunov`: one figure each; :mod:`.network` only for a run with a network model.
- :mod:`.overlay`: the rows of ``coopmj compare --out`` on shared axes.
"""
