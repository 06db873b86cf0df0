"""``identify``: staged output-error identification of a plant profile's parameters from experiment logs.

Stages (:mod:`ricsmc.ident._plans`): each stage frees its parameters, fits the experiments assigned to it with
the others held at their current values, and hands its estimates on; ``joint`` then refines every free
parameter on every fitted experiment by least squares from the staged values. A stage's global search is the
GA (``optimizer="ga"``) or differential evolution (``"de"``), optionally followed by the least-squares polish.

Prior. The free parameters start from the profile's defaults (or the ``prior`` record) and are searched in
[p0 / span, p0 span] within their declared bounds (:mod:`ricsmc.ident._space`). Every other field (the anchors
that fix each axis' scale, limits, stops, model choices) comes from the plant the experiments ran with (the
logs' scenario ``[plant]``), or from ``prior`` when given; ``fix`` overrides single values.

After the last stage the confidence of every free parameter is computed on the joint objective
(:mod:`ricsmc.ident._confidence`). Parameters the experiments do not excite are not estimated: they go back to
their prior values (``kept_prior``) and the rest is polished again, so the output never carries a value the
data did not produce.
"""

from __future__ import annotations

import dataclasses
import math
import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from .._config import ConfigError, build, to_dict
from ..plants import get_profile
from ._confidence import REL_TOL, Confidence, confidence
from ._data import Experiment, load_experiment
from ._evaluate import Evaluator
from ._objective import Block, Objective, Term, channel_nrmse, prepare_block, static_rms, torque_scale
from ._optimizers import DEConfig, GAConfig, jacobian, polish, run_de, run_ga
from ._plans import STAGE_ORDER, Plan, get_plan
from ._space import build_space

__all__ = ["identify", "IdentResult", "StageResult", "OPTIMIZERS"]

OPTIMIZERS = ("ga", "de")
#: progress(stage, phase, generation, best J, evaluations of the phase); phase "ga" | "de" | "ls"
Progress = Callable[[str, str, int, float, int], None]


@dataclass
class StageResult:
    """One stage: its free parameters and experiments, the cost before and after, evaluations, wall time."""

    name: str
    free: tuple[str, ...]
    experiments: tuple[str, ...]
    optimizer: str
    cost_start: float
    cost_global: float
    cost: float
    evals_global: int
    evals_polish: int
    wall: float
    history: list[float] = field(default_factory=list)
    values: dict[str, float] = field(default_factory=dict)


@dataclass
class IdentResult:
    """What :func:`identify` found (see the module docstring)."""

    profile: str
    params: Any
    prior: Any
    stages: list[StageResult]
    confidence: Confidence | None
    free: tuple[str, ...]
    fixed: tuple[str, ...]
    kept_prior: tuple[str, ...]
    fits: list[dict[str, Any]]
    experiments: dict[str, Experiment]
    blocks: dict[str, Block]
    holdout: tuple[str, ...]
    true_plant: dict[str, Any] | None
    evals: int
    wall: float
    backend: str
    optimizer: str
    n_sub: int = 1
    notes: list[str] = field(default_factory=list)

    def row(self, name: str) -> dict[str, Any]:
        """Table row of free parameter ``name``: prior, value, sd, half95, status (and true, when known)."""
        c = self.confidence
        i = self.free.index(name)
        out: dict[str, Any] = {"name": name, "prior": float(getattr(self.prior, name)),
                               "value": float(getattr(self.params, name))}  # fmt: skip
        if c is not None:
            out.update(sd=float(c.sd[i]), half95=float(c.half95[i]), rel_half95=float(c.rel_half95[i]),
                       status=c.status[i], partner=c.partner(i))  # fmt: skip
        if name in self.kept_prior:
            out["status"] = "not excited (prior kept)"
        if self.true_plant is not None and name in self.true_plant:
            out["true"] = float(self.true_plant[name])
        return out


def _as_experiment(item: str | Path | Experiment) -> Experiment:
    return item if isinstance(item, Experiment) else load_experiment(item)


def _unique_names(exps: list[Experiment]) -> list[Experiment]:
    seen: dict[str, int] = {}
    out = []
    for e in exps:
        k = seen.get(e.name, 0)
        seen[e.name] = k + 1
        out.append(e if k == 0 else dataclasses.replace(e, name=f"{e.name}#{k + 1}"))
    return out


def _base_record(plan: Plan, exps: list[Experiment], prior: Any) -> Any:
    prof = get_profile(plan.profile)
    if prior is not None:
        if getattr(prior, "profile", None) != plan.profile:
            raise ConfigError(f"prior is a {getattr(prior, 'profile', type(prior).__name__)!r} record; the logs are "
                              f"{plan.profile!r}")  # fmt: skip
        return prior
    defaults = to_dict(prof.params_type())
    plant = {k: v for k, v in exps[0].plant.items() if k not in plan.all_free}
    return build(prof.params_type, {**defaults, **plant, "profile": plan.profile}, "plant")


def _terms(plan: Plan, exps: list[Experiment], stage: str, holdout: set[str]) -> tuple[Term, ...]:
    out = []
    for e in exps:
        if e.name in holdout:
            continue
        spec = plan.experiment(e.name.split("#")[0])
        if spec is None:
            if stage == "joint":
                out.append(Term(e.name, (1.0, 1.0), False))
            continue
        if spec.holdout:
            continue
        if stage == "joint" or stage in spec.stages:
            out.append(Term(e.name, spec.weights, spec.static))
    return tuple(out)


def identify(
    logs: Sequence[str | Path | Experiment],
    *,
    stages: Sequence[str] | None = None,
    optimizer: str = "ga",
    ga: GAConfig | None = None,
    de: DEConfig | None = None,
    prior: Any = None,
    free: Sequence[str] | None = None,
    fix: dict[str, float] | None = None,
    span: float = 3.0,
    workers: int = 1,
    client: Any = None,
    use_polish: bool = True,
    polish_nfev: int = 40,
    validate: Sequence[str | Path | Experiment] = (),
    fit_dt: float | None = None,
    n_sub: int = 1,
    rel_tol: float = REL_TOL,
    keep_prior_unexcited: bool = True,
    progress: Progress | None = None,
    on_batch: Callable[[np.ndarray], None] | None = None,
) -> IdentResult:
    """Identify the parameters of the logs' plant profile (module docstring).

    Parameters
    ----------
    logs : experiment logs (paths or loaded :class:`~ricsmc.ident._data.Experiment`) to fit; the plan's
        ``validate`` experiments among them are held out.
    stages : subset of ``motors``, ``body``, ``coupling``, ``joint`` (default all, in that order).
    optimizer : ``ga`` or ``de`` for the global search of each staged stage.
    prior : a parameter record of the profile: starting values and every fixed field (default: see above).
    free : restrict the estimated parameters to these (default: the plan's; anchors only when named here).
    fix : parameter -> value, held fixed.
    span : the search box factor around the starting values.
    workers, client : batch evaluation on local processes or a Dask cluster (:class:`Evaluator`).
    use_polish, polish_nfev : least-squares polish after each global search, and its evaluation budget.
    validate : further held-out logs (predicted, never fitted).
    fit_dt, n_sub : fit step (default max(log dt, 20 ms)) and RK4 substeps per fit step.
    rel_tol : relative 95 % half-width below which a parameter counts as determined.
    keep_prior_unexcited : put parameters the data do not excite back to their prior values.
    progress : ``progress(stage, phase, generation, best J, evaluations)``.
    on_batch : called with every batch of unit-cube candidates (tests).
    """
    t_start = time.perf_counter()
    if optimizer not in OPTIMIZERS:
        raise ConfigError(f"optimizer must be one of {', '.join(OPTIMIZERS)}, got {optimizer!r}")
    if not logs:
        raise ConfigError("identification needs at least one experiment log")
    opts = _Options(optimizer, GAConfig() if ga is None else ga, DEConfig() if de is None else de, span,
                    use_polish, polish_nfev, int(n_sub), rel_tol, keep_prior_unexcited, progress)  # fmt: skip
    st = _setup(logs, validate, stages, prior, free, dict(fix or {}), fit_dt, opts)
    notes: list[str] = []
    with Evaluator(st.blocks, workers, client, on_batch) as ev:
        current, results = _run_stages(ev, st, opts, notes)
        current, conf, kept = _joint_confidence(ev, st, opts, current)
        evals, backend = ev.n_evals, ev.backend
    free_out = tuple(n for n in st.allowed if n not in kept) + kept
    if conf is not None and kept:
        conf = _pad_confidence(conf, kept, current)
    fits = _fit_table(st.plan, st.exps, st.blocks, st.holdout, st.prior, current, opts.n_sub, st.tscale)
    return IdentResult(st.plan.profile, current, st.prior, results, conf, free_out, st.fixed, kept, fits,
                       {e.name: e for e in st.exps}, st.blocks, tuple(sorted(st.holdout)), st.true_plant, evals,
                       time.perf_counter() - t_start, backend, optimizer, opts.n_sub, notes)  # fmt: skip


@dataclasses.dataclass(frozen=True)
class _Options:
    """The search options of :func:`identify`."""

    optimizer: str
    ga: GAConfig
    de: DEConfig
    span: float
    use_polish: bool
    polish_nfev: int
    n_sub: int
    rel_tol: float
    keep_prior_unexcited: bool
    progress: Progress | None

    def report(self, stage: str, phase: str) -> Callable[[int, float, int], None] | None:
        """The progress callback of one phase of a stage (None without ``progress``)."""
        if self.progress is None:
            return None
        progress = self.progress
        return lambda g, j, n: progress(stage, phase, g, j, n)


@dataclasses.dataclass(frozen=True)
class _Setup:
    """What :func:`identify` fits: the plan, the experiments (held-out ones named), the stages in order, the
    starting record, the free and fixed parameters, the fit blocks and the static residuals' scale."""

    plan: Plan
    prof: Any
    exps: list[Experiment]
    holdout: set[str]
    order: list[str]
    prior: Any
    allowed: tuple[str, ...]
    fixed: tuple[str, ...]
    blocks: dict[str, Block]
    tscale: tuple[float, float]
    true_plant: Any

    def objective(self, names: tuple[str, ...], rec: Any, terms: tuple[Term, ...], opts: _Options) -> Objective:
        space = build_space(self.prof.params_type, names, rec, opts.span)
        return Objective(self.plan.profile, rec, space, terms, opts.n_sub, self.tscale)


def _setup(logs: Sequence[str | Path | Experiment], validate: Sequence[str | Path | Experiment],
           stages: Sequence[str] | None, prior: Any, free: Sequence[str] | None, fix: dict[str, float],
           fit_dt: float | None, opts: _Options) -> _Setup:  # fmt: skip
    """Load and check the experiments, resolve the plan, the stages and the free parameters."""
    exps = _unique_names([_as_experiment(x) for x in logs] + [_as_experiment(x) for x in validate])
    profiles = sorted({e.profile for e in exps})
    if len(profiles) != 1:
        raise ConfigError(f"the logs mix plant profiles {', '.join(profiles)}; identify one rig at a time")
    plan = get_plan(profiles[0])
    prof = get_profile(plan.profile)
    holdout = {e.name for e in exps[len(logs) :]}
    for e in exps:
        spec = plan.experiment(e.name.split("#")[0])
        if spec is not None and spec.holdout:
            holdout.add(e.name)
    order = list(STAGE_ORDER if stages is None else stages)
    for s in order:
        if s not in STAGE_ORDER:
            raise ConfigError(f"stage must be one of {', '.join(STAGE_ORDER)}, got {s!r}")
    order = [s for s in STAGE_ORDER if s in order]
    base = _base_record(plan, exps, prior)
    if fix:
        base = build(prof.params_type, {**to_dict(base), **fix}, "fix")
    allowed = tuple(plan.all_free if free is None else free)
    for name in allowed:
        build_space(prof.params_type, (name,), base, opts.span)  # names a float parameter, else ConfigError
    allowed = tuple(p for p in allowed if p not in fix)
    fixed = tuple(p for p in plan.anchors if p not in allowed) + tuple(fix)
    blocks = {e.name: prepare_block(e, fit_dt) for e in exps}
    trues = [e.true_plant for e in exps]
    true_plant = trues[0] if trues[0] is not None and all(t == trues[0] for t in trues) else None
    return _Setup(plan, prof, exps, holdout, order, base, allowed, fixed, blocks, torque_scale(plan.profile, base),
                  true_plant)  # fmt: skip


def _run_stages(ev: Evaluator, st: _Setup, opts: _Options, notes: list[str]) -> tuple[Any, list[StageResult]]:
    """Each stage in order: a global search (GA or DE; none for ``joint``) from the current record, kept only
    when it improves the cost, then the least-squares polish; the record carried to the next stage."""
    current = st.prior
    results: list[StageResult] = []
    for stage in st.order:
        t0 = time.perf_counter()
        names = tuple(p for p in (st.allowed if stage == "joint" else st.plan.stage(stage).free) if p in st.allowed)
        terms = _terms(st.plan, st.exps, stage, st.holdout)
        if not names or not terms:
            notes.append(f"stage {stage} skipped: " + ("no free parameter" if not names else "no experiment"))
            continue
        obj = st.objective(names, current, terms, opts)
        z0 = obj.space.to_z(obj.space.prior)
        n0 = ev.n_evals
        J0 = float(ev.costs(obj, z0[None, :])[0])
        history: list[float] = []
        if stage == "joint":
            zg, Jg, eg = z0, J0, 0
        else:
            res = (run_ga(ev, obj, z0, opts.ga, opts.report(stage, "ga")) if opts.optimizer == "ga"
                   else run_de(ev, obj, z0, opts.de, opts.report(stage, "de")))  # fmt: skip
            zg, Jg, eg, history = res.z, res.cost, res.evals, res.history
            if Jg > J0:
                zg, Jg = z0, J0
        z, J, ep = zg, Jg, 0
        if opts.use_polish or stage == "joint":
            pr = polish(ev, obj, zg, opts.polish_nfev, opts.report(stage, "ls"))
            z, J, ep = pr.z, pr.cost, pr.evals
        theta = obj.space.to_theta(z)
        current = obj.record(theta)
        results.append(StageResult(stage, names, tuple(t.block for t in terms), opts.optimizer, J0, Jg, J,
                                   eg + (ev.n_evals - n0 - eg - ep), ep, time.perf_counter() - t0, history,
                                   dict(zip(names, map(float, theta), strict=True))))  # fmt: skip
    return current, results


def _joint_confidence(ev: Evaluator, st: _Setup, opts: _Options,
                      current: Any) -> tuple[Any, Confidence | None, tuple[str, ...]]:  # fmt: skip
    """Confidence on the joint objective; parameters the data do not excite are put back to their prior values
    (``keep_prior_unexcited``) and the rest polished again, once. Returns the record, the confidence and the
    parameters put back."""
    conf = None
    kept: tuple[str, ...] = ()
    names = tuple(p for p in st.allowed)
    terms = _terms(st.plan, st.exps, "joint", st.holdout)
    if names and terms:
        for _ in range(2):
            obj = st.objective(names, current, terms, opts)
            z = obj.space.to_z(obj.space.prior)
            r, G = jacobian(ev, obj, z, central=True)
            conf = confidence(obj.space, z, r, G, opts.rel_tol)
            off = tuple(n for n, s in zip(names, conf.status, strict=True) if s == "not excited")
            if not (opts.keep_prior_unexcited and off):
                break
            kept = kept + off
            current = dataclasses.replace(current, **{n: getattr(st.prior, n) for n in off})
            names = tuple(n for n in names if n not in off)
            if not names:
                conf = None
                break
            obj = st.objective(names, current, terms, opts)
            pr = polish(ev, obj, obj.space.to_z(obj.space.prior), opts.polish_nfev, opts.report("joint", "ls"))
            current = obj.record(obj.space.to_theta(pr.z))
    return current, conf, kept


def _pad_confidence(conf: Confidence, kept: tuple[str, ...], current: Any) -> Confidence:
    """The confidence padded with the parameters put back to their prior (infinite half-widths)."""
    k = len(kept)
    n = len(conf.names)
    corr = np.full((n + k, n + k), np.nan)
    corr[:n, :n] = conf.corr
    inf = np.full(k, np.inf)
    return Confidence(conf.names + kept, np.concatenate([conf.theta, [getattr(current, p) for p in kept]]),
                      np.concatenate([conf.sd, inf]), np.concatenate([conf.half95, inf]),
                      conf.status + ("not excited",) * k, corr, conf.kappa, conf.dof)  # fmt: skip


def _fit_table(plan: Plan, exps: list[Experiment], blocks: dict[str, Block], holdout: set[str], prior: Any,
               final: Any, n_sub: int, tscale: tuple[float, float]) -> list[dict[str, Any]]:  # fmt: skip
    """Per experiment and channel: role, NRMSE and fit % of the prior and of the identified model."""
    rows = []
    for e in exps:
        spec = plan.experiment(e.name.split("#")[0])
        b = blocks[e.name]
        role = "held out" if e.name in holdout else "fitted"
        if spec is not None and spec.static and e.name not in holdout:
            for rec_name, rec in (("prior", prior), ("identified", final)):
                rms = static_rms(b, rec, tscale)
                for c, ch in enumerate(("psi", "phi")):
                    rows.append({"experiment": e.name, "role": "fitted (static)", "channel": ch, "model": rec_name,
                                 "nrmse": float(rms[c]), "fit": math.nan, "windows": int(len(b.windows))})  # fmt: skip
            continue
        for rec_name, rec in (("prior", prior), ("identified", final)):
            nr, fit = channel_nrmse(b, rec, n_sub)
            for c, ch in enumerate(("psi", "phi")):
                rows.append({"experiment": e.name, "role": role, "channel": ch, "model": rec_name,
                             "nrmse": float(nr[c]), "fit": float(fit[c])})  # fmt: skip
    return rows
