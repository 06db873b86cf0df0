"""Units of the identification cost that need no simulation: the fit grid and the static RMS.

Oracles: the definitions in ``ricsmc.ident._objective``'s docstring. The fit grid averages the inputs over each
fit step of s = round(fit_dt / dt) log rows and samples the angles at its start; the static RMS is
sqrt(mean r^2) per axis of the settled windows' residuals.
"""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from ricsmc.ident import _objective as O
from ricsmc.ident._data import Experiment
from ricsmc.plants.ce150 import CE150Params


def _experiment(n: int, dt: float) -> Experiment:
    rng = np.random.default_rng(5)
    t = np.arange(n) * dt
    return Experiment("e", "e.parquet", "ce150", t, rng.normal(size=(n, 3)), rng.normal(size=(n, 2)),
                      np.full((n, 2), np.nan), np.zeros(10), dt)  # fmt: skip


@pytest.mark.parametrize(("dt", "fit_dt", "rows"), [(0.01, 0.03, 3), (0.01, 0.07, 7), (0.002, 0.02, 10)])
def test_fit_grid_averages_the_inputs_over_round_fit_dt_over_dt_rows(dt: float, fit_dt: float, rows: int) -> None:
    exp = _experiment(70, dt)
    blk = O.prepare_block(exp, fit_dt)
    n = 70 // rows
    assert blk.h == rows * dt
    assert np.array_equal(blk.U, exp.u[: n * rows].reshape(n, rows, 3).mean(axis=1))
    assert np.array_equal(blk.Y, exp.y[: n * rows : rows])


def test_static_rms_is_the_root_mean_square_of_the_residuals_per_axis(monkeypatch) -> None:
    r = np.array([3.0, -1.0, -4.0, 2.0, 0.0, 2.0])  # windows x (psi, phi), flattened as the residual is
    monkeypatch.setattr(O, "_static_residual", lambda *_a: r.copy())
    blk = dataclasses.replace(O.prepare_block(_experiment(20, 0.01)), windows=np.zeros((3, 5)))
    rms = O.static_rms(blk, CE150Params(), (1.0, 1.0))
    assert rms[0] == pytest.approx(np.sqrt((9 + 16 + 0) / 3)) and rms[1] == pytest.approx(np.sqrt((1 + 4 + 4) / 3))
    empty = dataclasses.replace(blk, windows=np.zeros((0, 5)))
    assert np.isnan(O.static_rms(empty, CE150Params(), (1.0, 1.0))).all()
