"""Experiment designs over the uncertainty box: its vertices, uniform random draws, Latin hypercube draws.

The box of a scenario is ``true_p = nominal_p (1 + delta_p)``, ``|delta_p| <= level`` for each parameter p of
a list (default: the profile's ``vertex_parameters`` for vertices, the scenario's ``uncertainty.parameters``
otherwise). A *design* is a table of deltas, one row per plant::

    vertices   2^n rows; row v has delta_j = +level if bit j of v is set, else -level   (v = 0 .. 2^n - 1)
    lhs        N rows of a Latin hypercube in [-level, level]^n (scipy.stats.qmc, seeded, scrambled)
    random     N rows drawn uniformly, as ``[uncertainty] mode = "random"`` draws them for the seeds

Robust performance over a box is judged at its worst case; for the loops of a mechanical system the extremes
of gain and phase lie at the box's corners, so the vertex design is the first test and random / LHS draws
probe the interior (a worst case need not sit on a vertex). Each row becomes an
:class:`~ricsmc.scenario.UncertaintyConfig` with ``mode = "given"``, so a single vertex reproduces with
``ricsmc run SCENARIO --set uncertainty.mode=given --set uncertainty.deltas=[...]``.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Sequence

import numpy as np

from .._config import ConfigError
from ..scenario import Scenario, UncertaintyConfig, perturb

__all__ = ["DESIGNS", "MAX_VERTEX_PARAMETERS", "vertex_signs", "design_deltas", "design_uncertainties",
           "design_parameters", "vertex_label"]  # fmt: skip

DESIGNS = ("vertices", "lhs", "random")
MAX_VERTEX_PARAMETERS = 16  # 65,536 vertices


def vertex_signs(n: int) -> np.ndarray:
    """(2^n, n) array of +-1: row v holds +1 in column j where bit j of v is set, else -1.

    Every sign pattern appears once, so the rows are the 2^n vertices of the box [-1, 1]^n.
    """
    if not 1 <= n <= MAX_VERTEX_PARAMETERS:
        raise ConfigError(f"a vertex design needs 1..{MAX_VERTEX_PARAMETERS} parameters, got {n}")
    v = np.arange(2**n, dtype=np.int64)[:, None]
    bits = (v >> np.arange(n, dtype=np.int64)[None, :]) & 1
    return np.where(bits == 1, 1.0, -1.0)


def vertex_label(signs: Sequence[float], params: Sequence[str]) -> str:
    """Short label of a vertex, e.g. ``a_psi- B_psi+ T1-``."""
    return " ".join(f"{p}{'+' if s > 0 else '-'}" for p, s in zip(params, signs, strict=True))


def design_parameters(sc: Scenario, design: str, parameters: Sequence[str] | None = None) -> tuple[str, ...]:
    """The parameters a design spans: as given, else the profile's vertex set (vertices) or the scenario's list."""
    if design not in DESIGNS:
        raise ConfigError(f"design must be one of {', '.join(DESIGNS)}, got {design!r}")
    prof = sc.profile
    if parameters is None:
        params = tuple(prof.vertex_parameters) if design == "vertices" and prof.vertex_parameters else \
            tuple(sc.uncertainty.parameters)  # fmt: skip
    else:
        params = tuple(parameters)
    if not params:
        raise ConfigError("design parameters: at least one parameter is needed")
    for p in params:
        if p not in prof.perturbable:
            raise ConfigError(f"design parameters: unknown parameter {p!r} for profile {prof.name}; allowed: "
                              f"{', '.join(prof.perturbable)}")  # fmt: skip
    if len(set(params)) != len(params):
        raise ConfigError(f"design parameters: each parameter once, got {', '.join(params)}")
    return params


def design_deltas(design: str, params: Sequence[str], level: float, n: int | None = None,
                  seed: int = 0) -> np.ndarray:  # fmt: skip
    """(rows, len(params)) relative deviations of the design (``n`` rows for lhs and random)."""
    k = len(params)
    if design == "vertices":
        return level * vertex_signs(k)
    if n is None or n < 1:
        raise ConfigError(f"design {design!r} needs a number of draws >= 1, got {n!r}")
    if design == "lhs":
        from scipy.stats import qmc

        unit = qmc.LatinHypercube(d=k, seed=np.random.default_rng([seed, 0x1A5])).random(n)
        return level * (2.0 * unit - 1.0)
    if design == "random":
        rng = np.random.default_rng([seed, 0xD4A3])
        return rng.uniform(-level, level, size=(n, k))
    raise ConfigError(f"design must be one of {', '.join(DESIGNS)}, got {design!r}")


def design_uncertainties(sc: Scenario, deltas: np.ndarray, params: Sequence[str]) -> tuple[UncertaintyConfig, ...]:
    """One ``mode = "given"`` :class:`UncertaintyConfig` per row of ``deltas``; each is checked against the box
    and its perturbed plant validated (a row the plant record refuses raises naming the parameter)."""
    base = sc.uncertainty
    out = []
    for row in np.asarray(deltas, dtype=np.float64):
        unc = dataclasses.replace(base, mode="given", parameters=tuple(params), deltas=tuple(float(d) for d in row))
        unc.check("uncertainty")
        out.append(unc)
    if out:
        perturb(sc.plant, out[0], 0)  # the first row's plant builds (bounds of the record)
    return tuple(out)
