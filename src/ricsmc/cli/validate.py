"""``ricsmc validate LOG``: how far is the rig (or any log) from the twin? Open-loop fit per channel."""

from __future__ import annotations

import json
from pathlib import Path
from typing import Annotated

import typer
from rich.markup import escape

from ._common import FitTable, _cannot, _fail, app, console


@app.command()
def validate(
    log: Annotated[Path, typer.Argument(metavar="LOG", hidden=True)],
    out: Annotated[
        Path | None,
        typer.Option(
            "--out", "-o", metavar="DIR", help="folder of the figure and the JSON (default: the log's folder)"
        ),
    ] = None,  # fmt: skip
    disturbances: Annotated[
        bool,
        typer.Option(
            "--disturbances",
            help="add the scenario's external torques to the twin (a twin's log; a rig's disturbances are real)",
        ),
    ] = False,  # fmt: skip
    window: Annotated[
        float,
        typer.Option(
            "--window",
            metavar="S",
            help="restart the twin from the logged state every S seconds (0: one open-loop run)",
        ),
    ] = 0.0,  # fmt: skip
) -> None:
    """Simulate the twin open-loop on a log's inputs from its initial state; print the fit per channel.

    Writes LOG-stem__validate.png (logged and twin angles, their difference) and LOG-stem__validate.json
    (NRMSE, largest error, fit percentage per channel). Exit 0, or 2 when the log cannot be read.
    """
    from ..rt.validate import validate_log

    folder = out if out is not None else log.parent
    stem = log.name.split(".")[0]
    try:
        rep = validate_log(log, folder / f"{stem}__validate.png", disturbances, window)
        (folder / f"{stem}__validate.json").write_text(json.dumps(rep.to_dict(), indent=1))
    except (ValueError, OSError, KeyError) as exc:
        raise _fail(_cannot("validate", log, exc)) from None
    table = FitTable(title=f"twin against {escape(log.name)} ({rep.rows} rows)")
    for head in ("channel", "NRMSE", "max |e| [deg]", "fit [%]"):
        table.add_column(escape(head), justify="right")  # rich would read "[deg]" as markup
    for name, c in rep.channels.items():
        table.add_row(name, f"{c['nrmse']:.4g}", f"{c['max_error_deg']:.4g}", f"{c['fit_percent']:.1f}")
    console.print(table)
    for note in rep.notes:
        console.print(f"note: {escape(note)}", highlight=False, soft_wrap=True)
    if window <= 0 and any(c["fit_percent"] < 50.0 for c in rep.channels.values()):
        console.print("note: one open-loop run drifts on a long log (the elevation is open-loop unstable above the "
                      "horizontal and friction integrates); --window 1 restarts the twin from the logged state every "
                      "second and measures the model, not the drift", highlight=False, soft_wrap=True)  # fmt: skip
    console.print(f"figure: {escape(rep.figure)}", highlight=False, soft_wrap=True)
