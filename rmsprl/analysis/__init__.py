"""Analysis of finished runs: run directories and multiruns → pandas tables, rankings, reports.

Everything here reads the files a run writes (``metrics.csv``, ``.hydra/``, ``failure.json``);
nothing imports the training code (:mod:`~rmsprl.analysis.launch` starts runs in a subprocess).

In layers: :mod:`~rmsprl.analysis.runs` reads runs, :mod:`~rmsprl.analysis.stats` computes over
arrays, :mod:`~rmsprl.analysis.plots` draws on Axes, :mod:`~rmsprl.analysis.markdown` writes
the reports' Markdown; :mod:`~rmsprl.analysis.figures` (the experiment registry),
:mod:`~rmsprl.analysis.sweep_report` and :mod:`~rmsprl.analysis.tables` are the command lines
built on them.
"""
