"""``tune``: search a law's gains over seeded draws of the uncertainty box with CMA-ES (``cma``).

Cost of a candidate c, over scenarios s, axes i and the tuning seeds (the same seeds for every candidate, so
candidates are compared on the same plants: common random numbers)::

    J(c) = sum_{s,i} [ med(IAE_si(c)) / IAE0_si  +  w_hf med(hf_si(c)) / hf0_si
                       + w_hf_cap max(0, med(hf_si(c)) / hf0_si - hf_cap) ]
           + w_fail * (runs that did not finish) + w_stop * sum_s (fraction of seeds with stop contact)_s
           + w_slide * sum_{s,i} max(0, 0.9 - med(sliding fraction_si))     (laws with a sliding band)
           + w_settle * sum_{s,i} mean(ss_error_si > 1 deg)                  (segments not settled within 1 deg)

where med is the median over seeds and IAE0, hf0 the medians of a *reference* configuration on the same seeds
(default the ``ric-ismc-retuned`` preset, so that every law is tuned against the same yardstick; with
``reference=None`` the starting configuration), IAE the integral of |e| [rad s] and hf the RMS of the inputs
above 5 Hz [MU] (:mod:`ricsmc.metrics`). The hf_cap hinge (default 1/3) encodes the target "high-frequency
input at most a third of the reference's". This is ``objective = "median"`` (the default).

Worst-case tuning (``objective = "max" | "quantile" | "cvar"``): the cost is computed per *row* r of the tuning
set (one plant, a vertex or a draw, with one noise seed), normalised by the reference on the same row::

    c_r = sum_i [ IAE_ri / IAE0_ri + w_hf hf_ri / hf0_ri + w_hf_cap max(0, hf_ri / hf0_ri - hf_cap) ]
          + w_stop [stop contact in r] + w_slide sum_i max(0, slide_target - slide_ri)
          + w_settle sum_i [ss_error_ri > 1 deg] + w_target * (target hinges of r)
    c_r = w_fail + max(c_r, max of c over the finished rows)        (r did not finish; inf if no row finished)
    J(c) = sum_s A({c_r : r in the tuning rows of s})

with A the maximum, the empirical q-quantile (the smallest c_r with at least a fraction q of the rows at or
below it) or CVaR_alpha (the mean of the worst fraction alpha of the rows, the boundary row weighted
fractionally). ``design = "vertices+random"`` makes the tuning set a seeded subset of the box's vertices plus
``tune_draws`` interior draws, each run with every tuning seed; the other vertices, ``holdout_draws`` other
draws and the ``holdout_seeds`` (disjoint from the tuning seeds) form the held-out set on which the start and
the best candidate are judged after the search (:func:`case_sets`, docs/tuning.md "Worst-case tuning").

The search runs in the unit cube, each tunable gain mapped to its declared bounds (log scale where declared:
:class:`ricsmc.laws.Tunable`), by CMA-ES with the given population and budget of candidate evaluations,
seeded. The best candidate ever evaluated (the start included) is returned, so the result is never worse than
the start on the tuning seeds. Every law gets the same procedure: the same scenarios, seeds, cost and budget
(``ricsmc tune`` records them in its output).

Layout (one responsibility a module): :mod:`._settings` (the procedure, the targets, their CLI parsing),
:mod:`._space` (the unit cube and the candidates), :mod:`._sets` (the tuning and held-out rows),
:mod:`._objective` (the cost), :mod:`._evaluate` (running candidates), :mod:`._problem` (one call's checked
inputs), :mod:`._search` (the CMA-ES loop), :mod:`._holdout` (the held-out evaluation), :mod:`._output`
(``tune.json``, ``preset.toml``, ``holdout.md``).
"""

from __future__ import annotations

from ._evaluate import Evaluator as Evaluator
from ._objective import Cost as Cost
from ._objective import aggregate, row_costs
from ._output import TuneResult, holdout_markdown, write_outputs
from ._search import tune
from ._sets import CaseSets as CaseSets
from ._sets import Rows as Rows
from ._sets import case_sets, split_vertices
from ._settings import AXES as AXES
from ._settings import ISSUE14_TARGETS, Targets, TuneSettings, parse_objective, parse_targets
from ._settings import MAX_DRAWS as MAX_DRAWS
from ._settings import MAX_ROW_CHUNK as MAX_ROW_CHUNK
from ._settings import OBJECTIVES as OBJECTIVES
from ._settings import ROBUST_SLIDE_TARGET as ROBUST_SLIDE_TARGET
from ._settings import SETTLE_LIMIT as SETTLE_LIMIT
from ._settings import SLIDE_TARGET as SLIDE_TARGET
from ._settings import TARGET_PRESETS as TARGET_PRESETS
from ._settings import TUNE_DESIGNS as TUNE_DESIGNS
from ._settings import objective_text as objective_text
from ._space import candidate_config, decode
from ._space import encode as encode

__all__ = ["TuneSettings", "TuneResult", "Targets", "ISSUE14_TARGETS", "tune", "candidate_config", "decode",
           "aggregate", "row_costs", "split_vertices", "case_sets", "parse_objective", "parse_targets",
           "holdout_markdown", "write_outputs"]  # fmt: skip
