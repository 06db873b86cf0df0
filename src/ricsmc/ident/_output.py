"""The identified parameter file: a TOML ``[plant]`` table the twin and the controllers' nominal model accept.

The file holds every field of the profile's parameter record (so it is a complete plant), one per line, the
estimated ones followed by a comment with their 95 % half-width and status. Use it with
``ricsmc paper --plant FILE``, ``ricsmc run SCENARIO --plant FILE``, or in a scenario of one's own by copying
the ``[plant]`` table (``docs/identification.md``). :func:`read_plant_file` reads and validates it back.
"""

from __future__ import annotations

import dataclasses
import math
import time
from pathlib import Path
from typing import Any

from .._config import ConfigError, build

__all__ = ["write_params", "read_plant_file", "toml_value"]


def toml_value(v: Any) -> str:
    """A TOML literal of a float (repr: round-trips exactly), bool, str or tuple."""
    if isinstance(v, bool):
        return "true" if v else "false"
    if isinstance(v, float):
        return repr(v) if math.isfinite(v) else ("nan" if math.isnan(v) else ("inf" if v > 0 else "-inf"))
    if isinstance(v, int):
        return str(v)
    if isinstance(v, str):
        return '"' + v.replace("\\", "\\\\").replace('"', '\\"') + '"'
    if isinstance(v, (tuple, list)):
        return "[" + ", ".join(toml_value(x) for x in v) + "]"
    raise TypeError(f"cannot write {type(v).__name__} to TOML")


def write_params(result: Any, path: str | Path) -> Path:
    """Write the identified record of ``result`` (:class:`~ricsmc.ident.IdentResult`) to ``path``."""
    from .._version import __version__

    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    rows = {n: result.row(n) for n in result.free}
    lines = [
        f"# Plant parameters identified by ricsmc {__version__} (ricsmc ident, {time.strftime('%Y-%m-%d %H:%M')})",
        f"# profile {result.profile}; optimizer {result.optimizer}; stages "
        f"{', '.join(s.name for s in result.stages) or 'none'}; {result.evals} candidate evaluations",
        "# experiments: " + ", ".join(sorted(result.experiments)),
        "# held out: " + (", ".join(result.holdout) or "none"),
        "# fixed (not estimated): " + (", ".join(result.fixed) or "none"),
        "# Estimated values carry their 95 % half-width from the local Hessian (docs/identification.md);",
        "# 'not excited' parameters keep their prior value. Use: ricsmc paper --plant THIS_FILE",
        "",
        "[plant]",
    ]
    for f in dataclasses.fields(result.params):
        v = getattr(result.params, f.name)
        line = f"{f.name} = {toml_value(v)}"
        if f.name in rows:
            r = rows[f.name]
            hw = r.get("rel_half95", math.inf)
            band = f"+-{100 * hw:.2g} %" if math.isfinite(hw) else "unbounded"
            line += f"  # estimated: {r.get('status', '')}, 95 % {band}, prior {r['prior']:.6g}"
        elif f.name in result.fixed:
            line += "  # fixed"
        lines.append(line)
    tmp = path.with_name(f".{path.name}.partial")
    tmp.write_text("\n".join(lines) + "\n", encoding="utf-8")
    tmp.replace(path)
    return path


def read_plant_file(path: str | Path) -> dict[str, Any]:
    """The validated ``[plant]`` table of a parameter file (ConfigError naming the file and the problem)."""
    from ..plants import DEFAULT_PROFILE, get_profile
    from ..scenario import read_toml

    p = Path(path)
    if not p.is_file():
        raise ConfigError(f"--plant: plant file {str(p)!r} does not exist or is not a regular file")
    try:
        data = read_toml(p)
    except ConfigError as exc:
        raise ConfigError(str(exc).replace("scenario file", "plant file", 1)) from None
    table = data.get("plant")
    if not isinstance(table, dict):
        raise ConfigError(f"plant file {str(p)!r} has no [plant] table")
    name = table.get("profile", DEFAULT_PROFILE)
    if not isinstance(name, str):
        raise ConfigError(f"plant file {str(p)!r}: plant.profile must be a string")
    prof = get_profile(name)
    build(prof.params_type, table, f"plant (from {p.name})")
    return dict(table)
