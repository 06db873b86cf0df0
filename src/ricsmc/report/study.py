"""The paper study: run both controllers of every configuration on the paper scenarios and report.

``run_paper_study(out_dir)`` runs, for each scenario ("paper-sim", "paper-ballast") and each configuration
(paper-literal gains, retuned gains), the RIC-ISMC and the DOB-SMC controller, then writes::

    out_dir/run.log                                  appended line by line while running
    out_dir/logs/{scenario}__{controller}.parquet    decimated logs (ricsmc.io.logs)
    out_dir/fig08_elevation_{config}.png             angles, first scenario   (paper Fig. 8)
    out_dir/fig09_azimuth_{config}.png               angles, first scenario   (paper Fig. 9)
    out_dir/fig10_elevation_error_{config}.png       errors, last scenario    (paper Fig. 10)
    out_dir/fig11_azimuth_error_{config}.png         errors, last scenario    (paper Fig. 11)
    out_dir/fig12_inputs_{config}.png                inputs, last scenario    (paper Fig. 12)
    out_dir/metrics.csv                              one row per run and axis (ricsmc.metrics)
    out_dir/report.html                              claims, metrics, figures, configuration

A run that diverges is kept (status "diverged") and reported; a configuration error (unknown scenario or
controller) stops the study before any run, and is written to ``run.log`` too.
"""

from __future__ import annotations

import csv
import time
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from .._config import ConfigError
from ..io.logs import write_log
from ..metrics import METRIC_COLUMNS, compute_metrics
from ..scenario import Scenario, load_scenario
from ..sim.result import SimResult
from ..sim.simulator import simulate
from . import figures as F
from .html import write_report

__all__ = [
    "run_paper_study",
    "StudyOutput",
    "PAPER_SCENARIOS",
    "PAPER_CONFIGS",
    "plan_runs",
    "evaluate_claims",
]

PAPER_SCENARIOS = ("paper-sim", "paper-ballast")
#: configuration name -> (RIC-ISMC controller, DOB-SMC controller)
PAPER_CONFIGS: dict[str, tuple[str, str]] = {
    "paper-literal": ("ric-ismc", "dob-smc"),
    "retuned": ("ric-ismc-retuned", "dob-smc-retuned"),
}
STOP_GRACE = 5.0  # s, stop contacts before this time are not reported
SAT_LIMIT = 0.5  # elevation saturation fraction above which a run is not called stabilised
SS_LIMIT = 1.0  # deg: a run settles when the steady-state error of every step segment is below this


@dataclass
class StudyOutput:
    """What :func:`run_paper_study` wrote and found."""

    out_dir: Path
    rows: list[dict[str, Any]]
    findings: list[dict[str, str]]
    figures: list[dict[str, Any]]
    logs: dict[tuple[str, str], Path]
    runs: list[dict[str, Any]]
    metrics_csv: Path
    report: Path
    run_log: Path
    results: dict[tuple[str, str], SimResult] = field(default_factory=dict, repr=False)


def plan_runs(scenarios: Sequence[str], configs: Mapping[str, tuple[str, ...]]) -> list[tuple[str, str]]:
    """The (scenario, controller) runs of a study, each controller once per scenario, in order."""
    ctrls: list[str] = []
    for pair in configs.values():
        ctrls += [c for c in pair if c not in ctrls]
    return [(s, c) for s in scenarios for c in ctrls]


class _RunLog:
    """Append-only text log, one timestamped line per event, flushed at once."""

    def __init__(self, path: Path):
        self.path = path
        path.parent.mkdir(parents=True, exist_ok=True)

    def __call__(self, msg: str) -> None:
        stamp = time.strftime("%Y-%m-%d %H:%M:%S")
        with self.path.open("a", encoding="utf-8") as fh:
            fh.write(f"{stamp}  {msg}\n")


def _fmt(v: Any) -> str:
    return repr(float(v)) if isinstance(v, float) else str(v)


def _write_csv(path: Path, rows: Sequence[Mapping[str, Any]]) -> Path:
    cols = list(METRIC_COLUMNS)
    for r in rows:
        cols += [k for k in r if k not in cols]
    with path.open("w", newline="") as fh:
        w = csv.writer(fh)
        w.writerow(cols)
        for r in rows:
            w.writerow([_fmt(r.get(c, "")) for c in cols])
    return path


def _row(rows: Sequence[Mapping[str, Any]], scenario: str, controller: str, axis: str) -> Mapping[str, Any]:
    for r in rows:
        if r["scenario"] == scenario and r["controller"] == controller and r["axis"] == axis:
            return r
    raise KeyError((scenario, controller, axis))


def _compare(
    rows: Sequence[Mapping[str, Any]],
    results: Mapping[tuple[str, str], SimResult],
    scenario: str,
    ric: str,
    dob: str,
    axis: str,
    keys: tuple[str, ...],
    fig: str,
) -> tuple[str, str]:
    """Verdict and evidence for "ric has lower ``keys`` than dob on ``axis`` of ``scenario``"."""
    rr, rd = results[(scenario, ric)], results[(scenario, dob)]
    if rr.status != "ok":
        return "no", f"{ric} did not finish on {scenario}: {rr.message}"
    a, b = _row(rows, scenario, ric, axis), _row(rows, scenario, dob, axis)
    parts = [f"{k}: {ric} {a[k]:.4g} vs {dob} {b[k]:.4g}" for k in keys]
    if rd.status != "ok":
        return "partly", f"{dob} diverged ({rd.message}); " + "; ".join(parts)
    better = [a[k] < b[k] for k in keys]
    verdict = "yes" if all(better) else ("partly" if any(better) else "no")
    evidence = "; ".join(parts) + f" ({scenario}, {fig})"
    # an ordering between runs that do not track (stops, saturation) is not the claimed behaviour
    unstable = [c for c, r in ((ric, rr), (dob, rd)) if _problems(r, rows, scenario, c)]
    if unstable and verdict == "yes":
        verdict = "partly"
        evidence += f"; but {' and '.join(unstable)} not stabilised (see the stability claim)"
    return verdict, evidence


def _stop_seconds(r: SimResult) -> float:
    """Seconds after STOP_GRACE during which a mechanical stop was touched."""
    return float(np.count_nonzero(r.stops[r.t >= STOP_GRACE])) * r.Ts


def _problems(r: SimResult, rows: Sequence[Mapping[str, Any]], s: str, c: str) -> list[str]:
    """Why run ``(s, c)`` does not count as stabilised (empty when it does).

    Stabilised means: the run finished, every step segment settles (steady-state error below SS_LIMIT on
    both axes) and the elevation input is not saturated most of the time. A limit cycle between the stops
    fails the settling test; a transient overshoot that touches a stop and then settles does not, and is
    reported as a fact.
    """
    sat = _row(rows, s, c, "psi")["sat_fraction"]
    why = []
    if r.status != "ok":
        why.append(r.message or r.status)
    if not sat < SAT_LIMIT:
        why.append(f"elevation input saturated {100 * sat:.0f} % of the time")
    for axis in ("psi", "phi"):
        ss = np.degrees(_row(rows, s, c, axis)["ss_error"])
        if not ss < SS_LIMIT:
            why.append(f"{axis} does not settle (steady-state error {ss:.2f} deg)")
    secs = _stop_seconds(r)
    if why and secs > 0:
        why.append(f"touches a mechanical stop for {secs:.1f} s")
    return why


def _stabilised(
    results: Mapping[tuple[str, str], SimResult],
    rows: Sequence[Mapping[str, Any]],
    runs: Sequence[tuple[str, str]],
) -> tuple[str, str]:
    good, evidence = 0, []
    for s, c in runs:
        why = _problems(results[(s, c)], rows, s, c)
        if why:
            evidence.append(f"{c} on {s}: " + ", ".join(why))
        else:
            good += 1
            sat = _row(rows, s, c, "psi")["sat_fraction"]
            evidence.append(
                f"{c} on {s}: settles, elevation saturated {100 * sat:.0f} %, stop contact "
                f"{_stop_seconds(results[(s, c)]):.1f} s after {STOP_GRACE:g} s"
            )
    verdict = "yes" if good == len(runs) else ("no" if good == 0 else "partly")
    return verdict, "; ".join(evidence)


def evaluate_claims(
    rows: Sequence[Mapping[str, Any]],
    results: Mapping[tuple[str, str], SimResult],
    configs: Mapping[str, tuple[str, ...]],
    angles_from: str,
    errors_from: str,
) -> list[dict[str, str]]:
    """The paper's claims checked against the metrics: dicts with claim, reproduces, evidence."""
    out: list[dict[str, str]] = []

    def add(claim: str, verdict_evidence: tuple[str, str]) -> None:
        out.append({"claim": claim, "reproduces": verdict_evidence[0], "evidence": verdict_evidence[1]})

    scenarios = list(dict.fromkeys(s for s, _ in results))
    for cfg, (ric, dob) in configs.items():
        add(
            f"[{cfg}] {ric} and {dob} gains stabilise the twin (all runs finish, every step settles to "
            f"< {SS_LIMIT:g} deg steady-state error, elevation input saturated < {100 * SAT_LIMIT:.0f} % of the time)",
            _stabilised(results, rows, [(s, c) for s in scenarios for c in (ric, dob)]),
        )
        err = ("max_abs_error", "iae")
        tracking_claims = (
            (
                "lower max error and IAE than DOB-SMC on the elevation over the whole range",
                angles_from,
                "psi",
                "Fig. 8",
            ),
            (
                "has lower max error and IAE than DOB-SMC on the azimuth over the whole range",
                angles_from,
                "phi",
                "Fig. 9",
            ),
            (
                "keeps a smaller elevation error than DOB-SMC with the ballast disturbance",
                errors_from,
                "psi",
                "Fig. 10",
            ),
            ("keeps a smaller azimuth error than DOB-SMC with the ballast disturbance", errors_from, "phi", "Fig. 11"),
        )
        for text, scenario, axis, fig in tracking_claims:
            add(f"[{cfg}] RIC-ISMC {text} ({fig})", _compare(rows, results, scenario, ric, dob, axis, err, fig))
        v1 = _compare(rows, results, errors_from, ric, dob, "psi", ("control_tv",), "Fig. 12")
        v2 = _compare(rows, results, errors_from, ric, dob, "phi", ("control_tv",), "Fig. 12")
        verdicts = {v1[0], v2[0]}
        verdict = "yes" if verdicts == {"yes"} else ("no" if verdicts == {"no"} else "partly")
        add(
            f"[{cfg}] RIC-ISMC inputs chatter less than DOB-SMC's (total variation of u1 and u2, Fig. 12)",
            (verdict, f"u1 {v1[1]}; u2 {v2[1]}"),
        )
    return out


_CAPTIONS = {
    "fig08": "Elevation psi (Table I angle, deg) of both controllers against the smoothed reference over the "
    "whole elevation range, with parametric uncertainty and wind (cf. paper Fig. 8).",
    "fig09": "Azimuth phi (deg) of both controllers against the smoothed reference (cf. paper Fig. 9).",
    "fig10": "Elevation tracking error (deg) with the ballast moved during the run (cf. paper Fig. 10); "
    "the jump at the ballast move shows the disturbance rejection.",
    "fig11": "Azimuth tracking error (deg) in the ballast test (cf. paper Fig. 11); the azimuth sees the "
    "ballast through the main-rotor reaction torque.",
    "fig12": "Inputs u1 (main motor), u2 (tail motor) and u3 (ballast) in MU with the Table I limits "
    "(dotted) in the ballast test (cf. paper Fig. 12); dense bands mean chattering.",
}


def run_paper_study(
    out_dir: str | Path,
    progress: Callable[[str], Any] | None = None,
    log_every: int = 10,
    duration_scale: float = 1.0,
    scenarios: Sequence[str] = PAPER_SCENARIOS,
    configs: Mapping[str, tuple[str, str]] | None = None,
    angles_from: str | None = None,
    errors_from: str | None = None,
) -> StudyOutput:
    """Run the paper study and write logs, figures, ``metrics.csv`` and ``report.html`` to ``out_dir``.

    Parameters
    ----------
    out_dir : output folder (created).
    progress : called with one human-readable line per event ("start ...", "ok ...", "diverged ...",
        "figures", "report"); the first word names the event.
    log_every : decimation of the Parquet logs (metrics use every sample).
    duration_scale : factor on every scenario's duration (shorter runs for tests).
    scenarios : scenario names or TOML paths.
    configs : configuration name -> (RIC-ISMC name, DOB-SMC name); default :data:`PAPER_CONFIGS`.
    angles_from, errors_from : scenario of Figs. 8-9 and of Figs. 10-12 (default: first and last).
    """
    from .. import __version__

    configs = dict(PAPER_CONFIGS if configs is None else configs)
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    log = _RunLog(out / "run.log")
    notify = progress or (lambda _msg: None)
    angles_from = angles_from or scenarios[0]
    errors_from = errors_from or scenarios[-1]
    plan = plan_runs(scenarios, configs)
    log(
        f"study started: ricsmc {__version__}, scenarios {', '.join(scenarios)}, configurations "
        f"{', '.join(f'{k}={v}' for k, v in configs.items())}, duration_scale {duration_scale:g}"
    )
    # resolve every scenario and controller first: a typo fails here, not after an hour of runs
    resolved: dict[str, Scenario] = {}
    try:
        if not duration_scale > 0:
            raise ConfigError(f"duration_scale must be > 0, got {duration_scale!r}")
        for name in scenarios:
            base = load_scenario(name)
            resolved[name] = load_scenario(name, {"duration": base.duration * duration_scale})
        for s, c in plan:
            resolved[s].controller_config(c)
    except ConfigError as exc:
        log(f"configuration error: {exc}")
        raise
    results: dict[tuple[str, str], SimResult] = {}
    logs: dict[tuple[str, str], Path] = {}
    runs: list[dict[str, Any]] = []
    rows: list[dict[str, Any]] = []
    for i, (s, c) in enumerate(plan, 1):
        sc = resolved[s]
        msg = f"start {s} / {c} ({i}/{len(plan)}, {sc.duration:g} s simulated)"
        log(msg)
        notify(msg)
        try:
            r = simulate(sc, controller=c, raise_on_failure=False)
        except Exception as exc:
            log(f"error {s} / {c}: {type(exc).__name__}: {exc}")
            raise
        results[(s, c)] = r
        path = write_log(r, out / "logs" / f"{sc.name}__{c}.parquet", "parquet", every=log_every)
        logs[(s, c)] = path
        rows += compute_metrics(r)
        if r.status == "ok":
            msg = f"ok {s} / {c} in {r.wall_time:.2f} s wall, log {path.relative_to(out)}"
        else:
            msg = f"diverged {s} / {c}: {r.message}; partial log {path.relative_to(out)}"
        log(msg)
        notify(msg)
        runs.append(
            {
                "scenario": s,
                "controller": c,
                "status": r.status,
                "message": r.message,
                "log": path.relative_to(out).as_posix(),
            }
        )
    metrics_csv = _write_csv(out / "metrics.csv", rows)
    log(f"metrics written: {metrics_csv.name} ({len(rows)} rows)")
    figs: list[dict[str, Any]] = []
    for cfg, pair in configs.items():
        ra = {c: results[(angles_from, c)] for c in pair}
        re = {c: results[(errors_from, c)] for c in pair}
        specs = [
            (
                "fig08",
                f"fig08_elevation_{cfg}.png",
                f"Elevation, {angles_from}, {cfg}",
                F.fig_angles,
                ra,
                "psi",
            ),
            ("fig09", f"fig09_azimuth_{cfg}.png", f"Azimuth, {angles_from}, {cfg}", F.fig_angles, ra, "phi"),
            (
                "fig10",
                f"fig10_elevation_error_{cfg}.png",
                f"Elevation error, {errors_from}, {cfg}",
                F.fig_errors,
                re,
                "psi",
            ),
            (
                "fig11",
                f"fig11_azimuth_error_{cfg}.png",
                f"Azimuth error, {errors_from}, {cfg}",
                F.fig_errors,
                re,
                "phi",
            ),
            ("fig12", f"fig12_inputs_{cfg}.png", f"Inputs, {errors_from}, {cfg}", F.fig_inputs, re, None),
        ]
        for key, fname, title, fn, res, axis in specs:
            if axis is None:
                fn(res, out / fname, title)
            else:
                fn(res, axis, out / fname, title)
            figs.append({"file": fname, "title": title, "caption": _CAPTIONS[key]})
    log(f"figures written: {len(figs)}")
    notify("figures written")
    findings = evaluate_claims(rows, results, configs, angles_from, errors_from)
    for f in findings:
        log(f"claim {f['reproduces']}: {f['claim']}")
    meta = {
        "title": "RIC-ISMC vs DOB-SMC on the CE 150 digital twin: paper study",
        "version": __version__,
        "created": time.strftime("%Y-%m-%d %H:%M:%S"),
        "notes": [
            f"Scenarios: {', '.join(scenarios)} (duration scale {duration_scale:g}); Figs. 8-9 from "
            f"{angles_from}, Figs. 10-12 from {errors_from}.",
            "Configurations: " + "; ".join(f"{k}: {' vs '.join(v)}" for k, v in configs.items()) + ".",
            f"Logs are decimated by {log_every}; metrics use every sample.",
            "'yes' means the twin shows the claimed ordering in the metrics; it does not compare numbers "
            "with the paper's figures.",
        ],
        "runs": runs,
        "scenarios": {n: sc.to_dict() for n, sc in resolved.items()},
    }
    report = write_report(out / "report.html", rows, figs, findings, meta)
    log(f"report written: {report.name}; study finished")
    notify("report written")
    return StudyOutput(out, rows, findings, figs, logs, runs, metrics_csv, report, out / "run.log", results)
