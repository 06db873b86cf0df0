"""The tuning's output: :class:`TuneResult` (``tune.json``, the ``preset.toml`` table) and the held-out
evaluation's Markdown (``holdout.md``)."""

from __future__ import annotations

import dataclasses
import json
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from ._settings import AXES, TuneSettings, objective_text


@dataclass
class TuneResult:
    """Best configuration, its cost and the history of every evaluation."""

    controller: str
    kind: str
    settings: TuneSettings
    start: dict[str, Any]
    best: dict[str, Any]
    cost_start: float
    cost_best: float
    history: list[dict[str, Any]] = field(default_factory=list)  # one row per candidate
    wall_time: float = 0.0
    holdout: dict[str, Any] | None = None  # the held-out evaluation of start and best (settings.evaluates_holdout)

    def to_json(self) -> str:
        d = {"controller": self.controller, "kind": self.kind, "settings": dataclasses.asdict(self.settings),
             "start": self.start, "best": self.best, "cost_start": self.cost_start, "cost_best": self.cost_best,
             "wall_time": self.wall_time, "history": self.history}  # fmt: skip
        if self.holdout is not None:
            d["holdout"] = self.holdout
        return json.dumps(d, indent=1)

    def preset_toml(self, name: str) -> str:
        """A ``[name]`` table for controllers.toml with the tuned values and their provenance."""
        s = self.settings
        what = f"{s.uncertainty} uncertainty" if s.design is None else f"design {s.design}"
        lines = [
            f"# {name}: `ricsmc tune {self.controller}` over {', '.join(s.scenarios)} ({what},",
            f"# seeds {s.seeds[0]}..{s.seeds[-1]}), CMA-ES popsize {s.popsize}, budget {s.budget}, seed {s.seed};",
            f"# cost {self.cost_start:.4g} -> {self.cost_best:.4g} against {s.reference or 'the start'}",
            f"# (w_hf {s.w_hf:g}, w_hf_cap {s.w_hf_cap:g} above {s.hf_cap:.3g}, w_fail {s.w_fail:g},",
            f"# w_stop {s.w_stop:g} per seed fraction, w_slide {s.w_slide:g}, w_settle {s.w_settle:g}).",
        ]
        if s.robust or s.design is not None or s.targets is not None or s.slide_target is not None:
            lines.append(f"# objective: {objective_text(s)}.")
        if self.holdout is not None:
            lines.append(f"# tuning set: {self.holdout['tuning']['text']}.")
            lines.append(f"# held out: {self.holdout['held_out']['text']}.")
            for r in self.holdout["results"]:
                if r["config"] == "best" or not any(
                    q["config"] == "best" and q["scenario"] == r["scenario"] for q in self.holdout["results"]
                ):
                    lines.append(f"#   {r['scenario']}, {r['set']}: {_result_text(r)}.")
        lines.append(f"[{name}]")
        for k, v in self.best.items():
            lines.append(f"{k} = {json.dumps(v)}")
        return "\n".join(lines) + "\n"


def _g(x: float | None, fmt: str = ".4g") -> str:
    return "-" if x is None else format(x, fmt)


def _result_text(r: dict[str, Any]) -> str:
    mm = r["metrics"]
    text = (f"worst IAE psi/phi {_g(mm['iae']['psi']['worst'], '.3g')}/{_g(mm['iae']['phi']['worst'], '.3g')} rad s, "
            f"worst hf u1/u2 {_g(mm['hf_rms']['psi']['worst'], '.3g')}/{_g(mm['hf_rms']['phi']['worst'], '.3g')}, "
            f"stop contact on {r['stop_rows']} and failed {r['failed']} of {r['rows']} rows")  # fmt: skip
    if r["meet_targets"] is not None:
        text += f", targets met on {r['meet_targets']} of {r['rows']}"
    return text


def holdout_markdown(res: TuneResult) -> str:
    """The held-out evaluation as a Markdown table (``holdout.md``)."""
    h = res.holdout
    if h is None:
        return ""
    s = res.settings
    u = h["input_unit"]
    lines = [
        f"# Held-out evaluation: `ricsmc tune {res.controller}`",
        "",
        f"- objective: {objective_text(s)}",
        f"- tuning set: {h['tuning']['text']}",
        f"- held-out set: {h['held_out']['text']}",
        f"- targets: {h['targets'] or 'none stated'}",
        f"- cost on the tuning set: {res.cost_start:.4g} (start) -> {res.cost_best:.4g} (best)",
        "",
        "Worst: the largest IAE, hf and stop time, the smallest sliding fraction over the set's rows "
        "(plant x noise seed); median over the finite rows.",
        "",
        f"| scenario | set | config | rows | failed | stop rows | worst IAE psi / phi [rad s] | median IAE psi / phi "
        f"| worst hf u1 / u2 [{u}] | median hf u1 / u2 | worst sliding fraction psi / phi | worst stop time [s] "
        f"| meeting targets |",
        "|---|---|---|---|---|---|---|---|---|---|---|---|---|",
    ]
    for r in h["results"]:
        mm = r["metrics"]

        def pair(key: str, which: str, fmt: str = ".3g", mm: dict[str, Any] = mm) -> str:
            return f"{_g(mm[key]['psi'][which], fmt)} / {_g(mm[key]['phi'][which], fmt)}"

        meet = "-" if r["meet_targets"] is None else f"{r['meet_targets']} of {r['rows']}"
        lines.append(f"| {r['scenario']} | {r['set']} | {r['config']} | {r['rows']} | {r['failed']} | "
                     f"{r['stop_rows']} | {pair('iae', 'worst')} | {pair('iae', 'median')} | "
                     f"{pair('hf_rms', 'worst')} | {pair('hf_rms', 'median')} | {pair('sliding_fraction', 'worst')} | "
                     f"{_g(mm['stop_time']['worst'], '.3g')} | {meet} |")  # fmt: skip
    lines += ["", "Worst rows (the configuration tuned last, per scenario and set):", ""]
    last = "best" if any(r["config"] == "best" for r in h["results"]) else "start"
    for r in h["results"]:
        if r["config"] != last:
            continue
        mm = r["metrics"]
        items = [f"IAE {a}: {mm['iae'][a]['worst_row'] or '-'}" for a in AXES]
        items += [f"hf {u_}: {mm['hf_rms'][a]['worst_row'] or '-'}" for u_, a in zip(("u1", "u2"), AXES, strict=True)]
        items.append(f"stop: {mm['stop_time']['worst_row'] if r['stop_rows'] else 'none'}")
        lines.append(f"- {r['scenario']}, {r['set']}: " + "; ".join(str(i) for i in items))
    return "\n".join(lines) + "\n"


def write_outputs(res: TuneResult, out: str | Path) -> dict[str, Path]:
    """``tune.json`` (history, settings, held-out evaluation), ``preset.toml`` (the tuned table) and, with a
    held-out evaluation, ``holdout.md`` into ``out``."""
    d = Path(out)
    d.mkdir(parents=True, exist_ok=True)
    paths = {"json": d / "tune.json", "preset": d / "preset.toml"}
    paths["json"].write_text(res.to_json())
    paths["preset"].write_text(res.preset_toml(f"{res.controller}-tuned"))
    if res.holdout is not None:
        paths["holdout"] = d / "holdout.md"
        paths["holdout"].write_text(holdout_markdown(res))
    return paths
