"""Command line (typer + rich): one module per command, registered on the shared ``app`` by import.

Configuration and simulation errors are printed in red on one line and exit with code 2; a diverged run
still writes its partial log; an interrupted run writes its partial log and exits 130
(docs/robustness.md). Adding a command is one module plus one import line below.
"""

from __future__ import annotations

from . import (  # noqa: F401  (registration by import)
    compare,
    ident,
    map,
    mc,
    paper,
    replay,
    report,
    rt,
    run,
    tune,
    twin_server,
    validate,
)
from ._common import app, parse_overrides

__all__ = ["app", "parse_overrides", "main"]

for _cmd in app.registered_commands:  # the command list shows each docstring's first line, not a cut sentence
    if _cmd.short_help is None and _cmd.callback is not None and _cmd.callback.__doc__:
        _cmd.short_help = _cmd.callback.__doc__.strip().splitlines()[0]


def main() -> None:
    """Entry point of the ``ricsmc`` script."""
    app()
