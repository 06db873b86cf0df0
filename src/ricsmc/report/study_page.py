"""The study's ``report.html``: the record it is drawn from (:class:`StudyPage`), the view the template
``study.html.j2`` reads (headline, method, per section the claims, ensembles, the box, figures, loops, map),
and :func:`write_study_page`."""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from ..plants import DEFAULT_PROFILE
from . import html as H
from .claims import ROBUST_TARGET, SETTLE_DEG, fair_summary, vertex_configs
from .inputs import PLAN_FILE, Section, StudyPlan
from .tables import ABSOLUTE, ensembles_table, loops_table, steps_table, verdict_counts, vertex_claim_table
from .writers import vertex_stem

__all__ = ["StudyPage", "write_study_page"]

Rows = Sequence[Mapping[str, Any]]


@dataclass(frozen=True)
class StudyPage:
    """Everything the study's page shows, read or computed by :func:`ricsmc.report.build.build_report`."""

    plan: StudyPlan
    out: Path  # the report's folder (figure paths relative to it)
    where: str  # the plan's folder relative to ``out``
    meta: Mapping[str, Any]  # version, created
    rows: Rows  # metrics.csv
    steps: Rows  # steps.csv
    claims: Rows  # claims.csv (with their keys)
    figs: Rows  # per figure: file, title, caption, section, configuration
    runs: Rows  # per run: scenario, controller, kind, status, message, log
    ens_rows: Rows  # ensembles.csv
    loop_rows: Rows  # loops.csv
    scenarios: Mapping[str, Any]  # name -> resolved scenario dict
    tables: Mapping[tuple[str, str], Any]  # the seeded ensembles
    map_info: Mapping[str, Any] | None = None  # the map section (title, paragraph, files)
    baselines: Sequence[Any] = ()  # literature.BaselineSection per section
    vmaps: Mapping[tuple[str, str], Any] = field(default_factory=dict)  # (scenario, controller) -> VertexMap
    fair: Rows = ()  # fair_verdicts.csv


def write_study_page(path: Path, page: StudyPage) -> Path:
    """Render ``study.html.j2`` for ``page`` into ``path``."""
    from .literature import baselines_view

    plan = page.plan
    n = len(plan.seeds)
    levels = " / ".join(f"±{100 * v:g} %" for v in sorted({e.scenario.uncertainty.level for e in page.tables.values()}))
    how = {"n": n, "seeds": f"{plan.seeds[0]}..{plan.seeds[-1]}" if n > 1 else str(plan.seeds[0]) if n else "none",
           "levels": levels, "vertices": bool(page.vmaps), "margin": f"{100 * plan.margin_rel:g}",
           "settle": f"{SETTLE_DEG:g}", "target": f"{100 * ROBUST_TARGET:g}", "log_every": plan.log_every,
           "band_hz": f"{plan.band_hz:g}", "scale": f"{plan.duration_scale:g}",
           "source": f"{page.where}/{PLAN_FILE}", "n_claims": len(page.claims)}  # fmt: skip
    return H.write_html(
        path,
        "study.html.j2",
        title=plan.title,
        meta=page.meta,
        headline=_headline(plan, page.claims, page.fair),
        how=how,
        sections=[_section(sec, page) for sec in plan.sections],
        baselines=baselines_view(page.baselines, page.out) if page.baselines else None,
        metrics=H.metrics_table(page.rows),
        runs=H.runs_table(page.runs),
        scenarios=H.scenario_texts(page.scenarios),
    )


def _claim_names(rows: Rows) -> str:
    names = dict.fromkeys(f"{r['metric']} {r['axis']} ({r['scenario']})" for r in rows)
    return ", ".join(names) if names else "none"


def _tracks(part: Rows, ric: str, dob: str) -> list[str]:
    """Whether each law tracks: its share of the seeds per scenario and axis, and at the vertices."""
    tracks = []
    shares: dict[str, dict[str, list[str]]] = {}
    for r in part:
        if r["key"] == "robust":
            mine = "RIC-ISMC" in str(r["claim"])
            share = float(r["median_ric"] if mine else r["median_dob"])
            shares.setdefault(str(r["scenario"]), {}).setdefault(ric if mine else dob, []).append(
                f"{r['axis']} {100 * share:.0f} %"
            )
    for scen, by in shares.items():
        per_law = ", ".join(f"{w} {' '.join(v)}" for w, v in by.items())
        tracks.append(f"tracks on the seeds of {scen}: {per_law}")
    for r in part:
        if r["key"] == "robust_vertices":
            n = int(r["n"])
            tracks.append(f"at the vertices {ric} tracks {r['axis']} on {int(r['n_track_ric'])} / {n}, "
                          f"{dob} on {int(r['n_track_dob'])} / {n}")  # fmt: skip
    return tracks


def _headline(plan: StudyPlan, claims: Rows, fair: Rows) -> list[dict[str, Any]]:
    """The first screen: per section and configuration, what the RIC-ISMC wins and loses against the DOB-SMC
    over the seeds, whether each law tracks (the absolute claim, over draws and at the vertices), and where the
    baseline is the more robust one at the worst vertex."""
    items = []
    for sec in plan.sections:
        for cfg, (ric, dob) in sec.configs.items():
            part = [r for r in claims if r["section"] == sec.name and r["configuration"] == cfg]
            comp = [r for r in part if r["key"] not in ABSOLUTE]
            rows = [r for r in fair if r["section"] == sec.name and r["configuration"] == cfg]
            items.append({"title": sec.title, "cfg": cfg, "ric": ric, "dob": dob, "counts": verdict_counts(comp),
                          "won": _claim_names([r for r in comp if r["verdict"] == "yes"]),
                          "lost": _claim_names([r for r in comp if r["verdict"] == "no"]),
                          "tracks": "; ".join(_tracks(part, ric, dob)),
                          "fair": fair_summary(rows, ric, dob) if rows else None})  # fmt: skip
    return items


def _caveats(rows: Rows) -> list[str]:
    """Per scenario and axis where neither controller tracks on most seeds (absolute claim below 50 % for both):
    a note that the comparisons there rank runs that do not track (the verdicts stand as computed)."""
    out = []
    robust = [r for r in rows if r["key"] == "robust"]
    for scenario in dict.fromkeys(r["scenario"] for r in robust):
        for axis in ("psi", "phi"):
            p = [float(r["median_ric"] if "RIC-ISMC" in str(r["claim"]) else r["median_dob"]) for r in robust
                 if r["scenario"] == scenario and r["axis"] == axis]  # fmt: skip
            if len(p) == 2 and max(p) < 0.5:
                out.append(f"{scenario}, {axis}: neither controller tracks on most seeds (RIC-ISMC {100 * p[0]:.0f} %, "
                           f"DOB-SMC {100 * p[1]:.0f} %); its comparisons rank runs that do not track.")  # fmt: skip
    return out


def _section(sec: Section, page: StudyPage) -> dict[str, Any]:
    """The view of one section: its notes, claims, ensembles, the box, figures, loop margins and map."""
    claims = [r for r in page.claims if r["section"] == sec.name]
    configs = []
    for cfg in sec.configs:  # one table per configuration, its counts as its caption
        part = [r for r in claims if r["configuration"] == cfg]
        comparative = [r for r in part if r["key"] not in ABSOLUTE]
        configs.append({"name": cfg, "counts": verdict_counts(comparative), "caveats": _caveats(part),
                        "table": H.claims_table(comparative)})  # fmt: skip
    at_vertices = [r for r in claims if r["key"] == "robust_vertices"]
    window = str(at_vertices[0]["window"]) if at_vertices else ""
    figures = []
    for cfg, pair in sec.configs.items():
        figs = [H.figure(f["file"], f["title"], f["caption"], page.out) for f in page.figs
                if f.get("section") == sec.name and f.get("configuration") == cfg]  # fmt: skip
        steps = [(s, steps_table(page.steps, s, pair)) for s in dict.fromkeys((sec.sim, *sec.scenarios))]
        figures.append({"name": cfg, "pair": pair, "figures": figs, "steps": steps})
    show_map = page.map_info is not None and sec.profile == DEFAULT_PROFILE  # the map is of the paper's rig
    return {
        "name": sec.name, "title": sec.title, "notes": _section_items(sec), "configs": configs,
        "robust": H.claims_table([r for r in claims if r["key"] == "robust"]),
        "vertex_claims": vertex_claim_table(at_vertices) if at_vertices else None,
        "vertex_window": window.split(";")[1].strip() if ";" in window else "",
        "ensembles": ensembles_table([r for r in page.ens_rows if r["scenario"] in sec.ensembles]),
        "box": _box(sec, page.vmaps, page.fair), "figures": figures,
        "loops": loops_table([r for r in page.loop_rows if r["section"] == sec.name], sec.controllers)
        if page.loop_rows else None,
        "map": _map(page, show_map),
    }  # fmt: skip


def _section_items(sec: Section) -> list[str]:
    return [f"Configurations: {'; '.join(f'{k}: {v[0]} vs {v[1]}' for k, v in sec.configs.items())}.",
            f"Scenarios: {', '.join(sec.scenarios)}; Figs. 8-9 and the sim claims from {sec.sim}"
            + (f", Figs. 10-12 and the ballast claims from {sec.ballast}" if sec.ballast else "") + ".",
            *sec.notes]  # fmt: skip


def _map(page: StudyPage, show: bool) -> dict[str, Any] | None:
    if not show or page.map_info is None:
        return None
    info = page.map_info
    caption = f"From ricsmc.analysis.paper_map (map/ of the study; {'quick' if page.plan.map_quick else 'full'} grids)."
    return {"title": info["title"], "paragraph": info["paragraph"],
            "figures": [H.figure(f, f"Map: {f}", caption, page.out) for f in info["files"]]}  # fmt: skip


_AGREE_CLASS = {"yes": "yes", "no": "no"}
_WHO = {"yes": ("RIC-ISMC", "yes"), "no": ("DOB-SMC (baseline)", "no"), "tie": ("tie", "tie"),
        "inconclusive": ("inconclusive", "inconclusive")}  # fmt: skip


def _box(sec: Section, vmaps: Mapping[tuple[str, str], Any], fair: Rows) -> list[dict[str, Any]]:
    """The section "Robustness over the uncertainty box" of ``sec``: per configuration with vertex ensembles, the
    targets met per vertex and the worst vertex of each law, the fair verdicts, the vertex map (failing vertices,
    the full map collapsed)."""
    from .vertices import RULE, grid_table

    out = []
    for cfg, ric, dob in vertex_configs(vmaps, sec) if vmaps else []:
        maps = {c: vmaps[(sec.sim, c)] for c in (ric, dob)}
        m = maps[ric]
        rows = [r for r in fair if r["section"] == sec.name and r["configuration"] == cfg]
        grids = []
        for c, vm in maps.items():
            failing = [i for i, ok in enumerate(vm.passed) if not ok]
            grids.append({"controller": c, "n_failing": len(failing), "n_rows": vm.n_rows,
                          "stem": vertex_stem(sec.sim, c), "failing": grid_table(vm, failing) if failing else None,
                          "collapse": len(failing) > 16, "full": grid_table(vm)})  # fmt: skip
        out.append({"cfg": cfg, "ric": ric, "dob": dob, "sim": sec.sim, "n_rows": m.n_rows, "n_seeds": m.n_seeds,
                    "level": f"{100 * m.level:g}", "plus": f"{1 + m.level:g}", "minus": f"{1 - m.level:g}",
                    "params": m.params, "rule": RULE, "targets": _targets_table(maps),
                    "summary": fair_summary(rows, ric, dob), "fair": _fair_table(rows, ric, dob),
                    "sentences": [r["sentence"] for r in rows], "grids": grids})  # fmt: skip
    return out


def _targets_table(maps: Mapping[str, Any]) -> H.Table:
    """Per target of the vertex map: how many vertices of each law meet it, its worst vertex and value."""
    head = ["target"]
    for c in maps:
        head += [f"{c}: vertices meeting it", "worst vertex", "its value"]
    body: list[list[Any]] = []
    cells: list[Any] = ["every judged target"]
    for vm in maps.values():
        ok = vm.n_rows - vm.n_failing
        cells += [H.Cell(f"{ok} / {vm.n_rows}", "yes" if ok == vm.n_rows else "no"), "", ""]
    body.append(cells)
    first = next(iter(maps.values()))
    for k, tr in enumerate(first.results):
        cells = [tr.target.title]
        for vm in maps.values():
            t = vm.results[k]
            if t.target.judged:
                ok = vm.n_rows - len(t.failing)
                meet = H.Cell(f"{ok} / {vm.n_rows}", "yes" if ok == vm.n_rows else "no")
            else:
                meet = H.Cell("not judged", "tie")
            w = t.worst_row
            label = str(vm.rows[w]["label"]) if w >= 0 else ""
            after = " (did not finish)" if w >= 0 and vm.rows[w]["not_finished"] else ""
            cells += [meet, H.Cell(label, "text", code=True, after=after), t.worst_value()]
        body.append(cells)
    return H.table(head, body)


def _fair_table(rows: Rows, ric: str, dob: str) -> H.Table:
    """The fair verdicts: per metric and axis each law's worst vertex beside its median over the draws."""
    head = ["metric", "axis", f"{ric}: worst vertex", "value", "median of the draws", f"{dob}: worst vertex",
            "value", "median of the draws", "margin ±", "more robust at the worst vertex",
            "median verdict (draws)", "agree"]  # fmt: skip
    body = []
    for r in rows:
        unit = str(r["unit"])
        du = H.display_unit(unit)
        w_text, w_cls = _WHO[str(r["worst_verdict"])]
        m_text, m_cls = _WHO[str(r["median_verdict"])]
        agree = str(r["agree"])
        body.append([f"{r['metric']} [{du}]" if du else str(r["metric"]), str(r["axis"]),
                     H.Cell(r["vertex_ric"], "text", code=True),
                     H.display_value(r["worst_ric"], unit), H.display_value(r["median_ric"], unit),
                     H.Cell(r["vertex_dob"], "text", code=True),
                     H.display_value(r["worst_dob"], unit), H.display_value(r["median_dob"], unit),
                     H.display_value(r["margin"], unit), H.Cell(w_text, f"text {w_cls}"),
                     H.Cell(m_text, f"text {m_cls}"),
                     H.Cell(agree, "text " + _AGREE_CLASS.get(agree, "inconclusive"))])  # fmt: skip
    return H.table(head, body)
