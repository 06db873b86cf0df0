"""Studies: the runs behind a report, written to files (the report phase, :mod:`ricsmc.report`, reads only those).

- :mod:`ricsmc.studies.paper`: the paper study (``ricsmc paper``), its plan, runs, ensembles, vertices, loops
  and map.
- :mod:`ricsmc.studies.compare`: several controllers on one scenario over the same seeds (``ricsmc compare``).
- :mod:`ricsmc.studies.literature`: the literature baselines' ensembles of the paper study.
"""
