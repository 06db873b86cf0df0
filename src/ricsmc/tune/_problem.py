"""The tuning problem of one call of :func:`ricsmc.tune.tune`: the scenarios, the law's tunable gains, the
start, the tuning rows (and the held-out sets) and the reference configuration, checked before any run."""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

from .._config import ConfigError, to_dict
from ..laws import get_law
from ..laws._spec import Tunable
from ..scenario import Scenario, load_scenario
from ._sets import CaseSets, Rows, _design_rows, case_sets
from ._settings import TuneSettings


@dataclass(frozen=True)
class Problem:
    """What a search runs: ``controller`` (law ``kind``) tuned over ``scs`` on ``tune_rows`` (one per scenario),
    normalised by ``ref_cfg`` (named ``ref_name``); ``sets`` the tuning and held-out plants when
    ``st.evaluates_holdout``."""

    controller: str
    kind: str
    st: TuneSettings
    scs: tuple[Scenario, ...]
    tunables: tuple[Tunable, ...]
    start: dict[str, Any]
    sets: tuple[CaseSets, ...] | None
    tune_rows: tuple[Rows, ...]
    ref_name: str
    ref_cfg: dict[str, Any]


def problem_of(controller: str, st: TuneSettings, scenario_overrides: dict[str, Any] | None,
               workers: int | None) -> tuple[Problem, int]:  # fmt: skip
    """The problem of ``tune(controller, st, ...)`` and its number of local worker processes (``workers``,
    default the cores); a configuration error is raised here, before any run."""
    from ..sim._ensemble_workers import local_cores

    st.check()
    scs = [load_scenario(s, scenario_overrides) for s in st.scenarios]
    profiles = sorted({sc.plant.profile for sc in scs})
    if len(profiles) > 1:
        which = ", ".join(f"{n}: {sc.plant.profile}" for n, sc in zip(st.scenarios, scs, strict=True))
        raise ConfigError(f"scenarios: one gain set cannot be tuned over plant profiles {', '.join(profiles)} "
                          f"together ({which})")  # fmt: skip
    base_cfg = scs[0].controller_config(controller)
    law = get_law(base_cfg.kind, f"controllers.{controller}.kind")
    if not law.tunable:
        raise ConfigError(f"law {law.kind!r} declares no tunable gains")
    start = to_dict(base_cfg)
    n_workers = local_cores() if workers is None else int(workers)
    if n_workers < 1:
        raise ConfigError(f"workers must be >= 1, got {workers}")
    seeds = tuple(int(s) for s in st.seeds)
    sets = [case_sets(st, sc) for sc in scs] if st.evaluates_holdout else None
    if st.design is None:
        tune_rows = [Rows(None, seeds, tuple(f"seed {s}" for s in seeds), None) for _ in scs]
    else:
        assert sets is not None
        tune_rows = [_design_rows(sc, *cs.tuning_plants(), cs.params, seeds) for sc, cs in zip(scs, sets, strict=True)]
    if st.reference is None:
        ref_name, ref_cfg = controller, start
    else:
        ref_name, ref_cfg = st.reference, to_dict(scs[0].controller_config(st.reference))
    problem = Problem(controller, law.kind, st, tuple(scs), tuple(law.tunable), start,
                      None if sets is None else tuple(sets), tuple(tune_rows), ref_name, ref_cfg)  # fmt: skip
    return problem, n_workers
