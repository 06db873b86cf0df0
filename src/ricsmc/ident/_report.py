"""The validation report of an identification: ``report.md``, ``report.html`` and figures.

Contents: the stages (cost before / after, evaluations, wall time), the parameter table (prior, identified,
95 % half-width from the local Hessian, status, strongest correlation; the simulated plant's value when the
logs come from the twin), the fit of every experiment per channel for the prior and the identified model
(held-out experiments marked), and per experiment a figure of measured and simulated angles with the
residuals; one figure of the best cost per generation of every stage.
"""

from __future__ import annotations

import html
import math
from pathlib import Path
from typing import Any

import numpy as np

__all__ = ["write_report"]


def _fmt(v: Any, digits: int = 4) -> str:
    if isinstance(v, float):
        if math.isnan(v):
            return "–"
        if math.isinf(v):
            return "∞"
        return f"{v:.{digits}g}"
    return str(v)


def _table(head: list[str], rows: list[list[str]]) -> list[str]:
    out = ["| " + " | ".join(head) + " |", "|" + "---|" * len(head)]
    out += ["| " + " | ".join(r) + " |" for r in rows]
    return out


def _figures(res: Any, out: Path) -> list[tuple[str, str]]:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from ._objective import simulate_block

    figs: list[tuple[str, str]] = []
    for name, b in res.blocks.items():
        spec_static = any(r["experiment"] == name and r["role"].endswith("(static)") for r in res.fits)
        if spec_static:
            continue
        t = b.t0 + np.arange(b.Y.shape[0]) * b.h
        Yp = simulate_block(b, res.prior, res.n_sub)
        Yi = simulate_block(b, res.params, res.n_sub)
        fig, ax = plt.subplots(2, 2, figsize=(11, 6), sharex=True)
        for c, lab in enumerate(("elevation", "azimuth")):
            ax[0, c].plot(t, np.degrees(b.Y[:, c]), "k", lw=1.2, label="measured")
            ax[0, c].plot(t, np.degrees(Yp[:, c]), color="tab:orange", lw=0.9, ls="--", label="prior model")
            ax[0, c].plot(t, np.degrees(Yi[:, c]), color="tab:blue", lw=0.9, label="identified")
            ax[0, c].set_ylabel(f"{lab} [deg]")
            ax[1, c].plot(t, np.degrees(Yi[:, c] - b.Y[:, c]), color="tab:blue", lw=0.8)
            ax[1, c].set_ylabel(f"{lab} residual [deg]")
            ax[1, c].set_xlabel("t [s]")
        ax[0, 0].legend(loc="best", fontsize=8)
        role = "held out" if name in res.holdout else "fitted"
        fig.suptitle(f"{name} ({role})")
        fig.tight_layout()
        f = out / f"fit_{name.replace('#', '_')}.png"
        fig.savefig(f, dpi=90)
        plt.close(fig)
        figs.append((f.name, f"{name} ({role}): measured, prior and identified model, residuals"))
    if any(s.history for s in res.stages):
        fig, ax = plt.subplots(figsize=(7, 4))
        for s in res.stages:
            if s.history:
                ax.semilogy(s.history, label=f"{s.name} ({s.optimizer})")
        ax.set_xlabel("generation")
        ax.set_ylabel("best cost J")
        ax.legend()
        fig.tight_layout()
        fig.savefig(out / "convergence.png", dpi=90)
        plt.close(fig)
        figs.append(("convergence.png", "best cost per generation of each stage"))
    return figs


def write_report(res: Any, out_dir: str | Path, figures: bool = True) -> tuple[Path, Path]:
    """Write ``report.md`` and ``report.html`` (and the figures) for ``res`` into ``out_dir``."""
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    lines = [f"# Identification report: {res.profile}", ""]
    lines += [f"Optimizer `{res.optimizer}`, backend {res.backend}, {res.evals} candidate evaluations, "
              f"{res.wall:.1f} s wall ({res.evals / max(res.wall, 1e-9):.1f} evaluations/s).", ""]  # fmt: skip
    lines += ["Fixed (not estimated): " + (", ".join(f"`{p}`" for p in res.fixed) or "none") + ".", ""]
    for n in res.notes:
        lines.append(f"- {n}")
    lines += ["## Stages", ""]
    head = ["stage", "free", "experiments", "J start", "J global", "J final", "evals (global + LS)", "wall [s]"]
    lines += _table(head, [[s.name, ", ".join(s.free), ", ".join(s.experiments), _fmt(s.cost_start),
                            _fmt(s.cost_global), _fmt(s.cost), f"{s.evals_global} + {s.evals_polish}", f"{s.wall:.1f}"]
                           for s in res.stages])  # fmt: skip
    lines += ["", "## Parameters", "",
              "95 % half-width from the local Hessian (J'J of the residuals at the optimum, inflated for residual "
              f"autocorrelation, kappa = {_fmt(res.confidence.kappa if res.confidence else math.nan, 3)}). "
              "*determined*: half-width at most 10 % of the value; *poorly determined*: the experiments constrain "
              "it weakly or only in combination with its partner; *not excited*: no output moves with it (the prior "
              "value is kept).", ""]  # fmt: skip
    true = res.true_plant is not None
    head = ["parameter", "prior", "identified", "95 % ±", "status", "strongest correlation"]
    if true:
        head += ["simulated plant", "error"]
    rows = []
    for n in res.free:
        r = res.row(n)
        hw = r.get("rel_half95", math.nan)
        partner = r.get("partner", ("", 0.0))
        row = [f"`{n}`", _fmt(r["prior"]), _fmt(r["value"]), f"{100 * hw:.2g} %" if math.isfinite(hw) else "∞",
               r.get("status", ""), f"{partner[0]} ({partner[1]:+.2f})" if partner[0] else ""]  # fmt: skip
        if true:
            tv = r.get("true", math.nan)
            row += [_fmt(tv), f"{100 * (r['value'] / tv - 1):+.2f} %" if tv else "–"]
        rows.append(row)
    lines += _table(head, rows)
    lines += ["", "## Fit per experiment and channel", "",
              "NRMSE = RMS(model − measured) / max(std(measured), 2°); fit = 100 (1 − ‖ŷ − y‖ / ‖y − ȳ‖) %. "
              "Static experiments: RMS of the net torque at the settled windows / the axis' rotor torque at its "
              "limit.", ""]  # fmt: skip
    frows = []
    by: dict[tuple[str, str], dict[str, Any]] = {}
    for f in res.fits:
        by.setdefault((f["experiment"], f["channel"]), {})[f["model"]] = f
    for (e, ch), d in by.items():
        p, i = d.get("prior", {}), d.get("identified", {})
        frows.append([e, i.get("role", ""), ch, _fmt(p.get("nrmse", math.nan), 3), _fmt(i.get("nrmse", math.nan), 3),
                      _fmt(p.get("fit", math.nan), 4), _fmt(i.get("fit", math.nan), 4)])  # fmt: skip
    lines += _table(["experiment", "role", "channel", "NRMSE prior", "NRMSE identified", "fit % prior",
                     "fit % identified"], frows)  # fmt: skip
    figs = _figures(res, out) if figures else []
    if figs:
        lines += ["", "## Figures", ""]
        for f, cap in figs:
            lines += [f"![{cap}]({f})", "", f"*{cap}*", ""]
    md = out / "report.md"
    md.write_text("\n".join(lines) + "\n", encoding="utf-8")
    page = out / "report.html"
    page.write_text(_html(lines), encoding="utf-8")
    return md, page


def _html(lines: list[str]) -> str:
    """A minimal HTML rendering of the markdown subset used above (headings, tables, images, text)."""
    body: list[str] = []
    i = 0
    while i < len(lines):
        ln = lines[i]
        if ln.startswith("| "):
            rows = []
            while i < len(lines) and lines[i].startswith("|"):
                if not lines[i].startswith("|---"):
                    rows.append([c.strip() for c in lines[i].strip("|").split("|")])
                i += 1
            body.append("<table>")
            for k, r in enumerate(rows):
                tag = "th" if k == 0 else "td"
                body.append("<tr>" + "".join(f"<{tag}>{html.escape(c).replace('`', '')}</{tag}>" for c in r) + "</tr>")
            body.append("</table>")
            continue
        if ln.startswith("# "):
            body.append(f"<h1>{html.escape(ln[2:])}</h1>")
        elif ln.startswith("## "):
            body.append(f"<h2>{html.escape(ln[3:])}</h2>")
        elif ln.startswith("!["):
            cap, src = ln[2:].split("](", 1)
            body.append(f'<figure><img src="{html.escape(src[:-1])}" alt="{html.escape(cap)}"></figure>')
        elif ln.strip():
            body.append(f"<p>{html.escape(ln).replace('`', '')}</p>")
        i += 1
    style = ("body{font-family:sans-serif;max-width:1100px;margin:2em auto}table{border-collapse:collapse}"
             "td,th{border:1px solid #ccc;padding:3px 6px;font-size:90%}img{max-width:100%}")  # fmt: skip
    return f"<!doctype html><html><head><meta charset='utf-8'><style>{style}</style></head><body>" + "\n".join(
        body) + "</body></html>\n"  # fmt: skip
