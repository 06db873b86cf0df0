"""The tuning and held-out sets: the vertex split, the interior draws, and the rows (plant x seed) run."""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass
from typing import NamedTuple

import numpy as np

from .._config import ConfigError
from ..scenario import Scenario, UncertaintyConfig
from ._settings import TuneSettings


def split_vertices(n_vertices: int, fraction: float, seed: int) -> tuple[tuple[int, ...], tuple[int, ...]]:
    """(tuning, held-out) vertex indices, each sorted: the first round(fraction n) of a permutation seeded by
    ``seed`` tune, the rest are held out."""
    perm = np.random.default_rng([int(seed), 0x5B17]).permutation(n_vertices)
    n_tune = min(n_vertices, max(0, math.floor(fraction * n_vertices + 0.5)))
    return tuple(sorted(int(v) for v in perm[:n_tune])), tuple(sorted(int(v) for v in perm[n_tune:]))


@dataclass(frozen=True)
class CaseSets:
    """The plants of the tuning and held-out sets of one scenario (deltas over ``params``, true = nominal (1 + d))."""

    params: tuple[str, ...]
    level: float
    signs: np.ndarray  # (2^n, n) of +-1: row v = vertex v (designs.vertex_signs)
    vertices: np.ndarray  # (2^n, n): the deltas of every vertex, level * signs
    tune_vertices: tuple[int, ...]
    held_vertices: tuple[int, ...]
    tune_draws: np.ndarray  # (tune_draws, n), drawn with seed 2 split_seed (design vertices+random; else none)
    holdout_draws: np.ndarray  # (holdout_draws, n), drawn with seed 2 split_seed + 1

    def vertex_label(self, v: int) -> str:
        from ..sim.designs import vertex_label

        return f"v{v} {vertex_label(self.signs[v], self.params)}"

    def tuning_plants(self) -> tuple[np.ndarray, tuple[str, ...]]:
        labels = tuple(self.vertex_label(v) for v in self.tune_vertices) + tuple(
            f"tuning draw {j}" for j in range(len(self.tune_draws)))  # fmt: skip
        deltas = np.concatenate([self.vertices[list(self.tune_vertices)], self.tune_draws])
        return deltas.reshape(-1, len(self.params)), labels

    def check_plants(self) -> tuple[np.ndarray, tuple[str, ...], np.ndarray]:
        """Every vertex, then the held-out draws; and the mask of the held-out plants among them."""
        n_v = len(self.vertices)
        labels = tuple(self.vertex_label(v) for v in range(n_v)) + tuple(
            f"held-out draw {j}" for j in range(len(self.holdout_draws)))  # fmt: skip
        held = np.zeros(len(labels), dtype=bool)
        held[list(self.held_vertices)] = True
        held[n_v:] = True
        return np.concatenate([self.vertices, self.holdout_draws]).reshape(-1, len(self.params)), labels, held


def case_sets(st: TuneSettings, sc: Scenario) -> CaseSets:
    """The tuning and held-out plants of scenario ``sc``: its box over ``st.design_parameters`` (default the
    profile's vertex parameters) at the scenario's level; the vertices split by :func:`split_vertices` (with no
    design every vertex is held out: the tuner saw random draws only)."""
    from ..sim.designs import design_deltas, design_parameters, vertex_signs

    params = design_parameters(sc, "vertices", st.design_parameters)
    level = sc.uncertainty.level
    signs = vertex_signs(len(params))
    verts = design_deltas("vertices", params, level)
    fraction = st.tune_fraction if st.design is not None else 0.0
    tune_v, held_v = split_vertices(len(verts), fraction, st.split_seed)
    n_td = st.tune_draws if st.design is not None else 0
    empty = np.zeros((0, len(params)))
    td = design_deltas("random", params, level, n_td, 2 * st.split_seed) if n_td else empty
    hd = design_deltas("random", params, level, st.holdout_draws, 2 * st.split_seed + 1) if st.holdout_draws else empty
    if not tune_v and not len(td) and st.design is not None:
        raise ConfigError("tune: the tuning set is empty (tune_fraction rounds to no vertex and tune_draws is 0)")
    if not held_v and not len(hd):
        raise ConfigError(f"tune: the held-out set is empty (tune_fraction {st.tune_fraction:g} leaves no vertex of "
                          f"{len(verts)} out and holdout_draws is 0)")  # fmt: skip
    return CaseSets(params, level, signs, verts, tune_v, held_v, td, hd)


class Rows(NamedTuple):
    """The runs of one scenario: per run its uncertainty (None: the scenario's, drawn by seed), seed and label."""

    draws: tuple[UncertaintyConfig, ...] | None
    seeds: tuple[int, ...]
    labels: tuple[str, ...]
    params: tuple[str, ...] | None


def _design_rows(sc: Scenario, deltas: np.ndarray, labels: Sequence[str], params: tuple[str, ...],
                 seeds: Sequence[int]) -> Rows:  # fmt: skip
    """Every plant once per seed, plants outer (as simulate_many's designs)."""
    from ..sim.designs import design_uncertainties

    unc = design_uncertainties(sc, deltas, params)
    draws = tuple(u for u in unc for _ in seeds)
    rseeds = tuple(int(s) for _ in unc for s in seeds)
    rlabels = tuple(f"{lab} / seed {s}" for lab in labels for s in seeds)
    return Rows(draws, rseeds, rlabels, params)
