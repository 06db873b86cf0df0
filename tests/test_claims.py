"""The claim table of the study (ricsmc.report.claims) on made-up ensemble tables. Oracle: the documented rules
(paired median difference against a 5 % margin, +inf for a run that did not finish, per axis, the window after
the ballast move, the Wilson interval against the target) applied to data whose answer is known by construction."""

from __future__ import annotations

import math

import numpy as np
import pytest

from ricsmc.metrics import METRIC_KEYS, WINDOW_KEYS
from ricsmc.report.claims import CLAIM_COLUMNS, ROBUST_TARGET, evaluate_claims, paired_rows, robust_rows
from ricsmc.report.inputs import Section
from ricsmc.scenario import load_scenario
from ricsmc.sim.ensemble import EnsembleResult

RNG = np.random.default_rng(5)
N = 40
BASE = 1.0 + 0.1 * RNG.standard_normal(N)  # per-seed level shared by both controllers (paired draws)
SECTION = Section(name="t", title="test", profile="ce150", configs={"c": ("ric", "dob")},
                  scenarios=("paper-sim", "paper-ballast-robust"), ensembles=("paper-sim", "paper-ballast-robust"),
                  sim="paper-sim", ballast="paper-ballast-robust")  # fmt: skip


def _table(scenario: str, controller: str, values: dict[str, tuple[np.ndarray, np.ndarray]] | None = None,
           status: np.ndarray | None = None, seeds: np.ndarray | None = None) -> EnsembleResult:  # fmt: skip
    """An ensemble of N runs: every metric and window column BASE on both axes unless ``values`` sets it."""
    sc = load_scenario(scenario)
    seeds = np.arange(N) if seeds is None else seeds
    st = np.array(["ok"] * N, dtype=object) if status is None else status
    cols: dict[str, np.ndarray] = {
        "run": np.repeat(np.arange(N), 2), "seed": np.repeat(seeds, 2), "axis": np.array(["psi", "phi"] * N, object),
        "status": np.repeat(st, 2), "message": np.array([""] * 2 * N, dtype=object),
    }  # fmt: skip
    names = list(METRIC_KEYS) + [f"after_ballast.{k}" for k in WINDOW_KEYS]
    for k in names:
        psi, phi = (values or {}).get(k, (BASE, BASE))
        cols[k] = np.column_stack([psi, phi]).ravel()
    cols["stop_time"] = np.zeros(2 * N) if "stop_time" not in (values or {}) else cols["stop_time"]
    cols["ss_error"] = np.full(2 * N, math.radians(0.2)) if "ss_error" not in (values or {}) else cols["ss_error"]
    cols["log"] = np.array([""] * 2 * N, dtype=object)
    return EnsembleResult(sc, controller, cols)


def _rows(rows: list[dict], **match: str) -> list[dict]:
    return [r for r in rows if all(r[k] == v for k, v in match.items())]


def _tables(ric: dict | None = None, dob: dict | None = None, ric_status: np.ndarray | None = None) -> dict:
    return {(s, c): _table(s, c, v, st) for s in SECTION.ensembles
            for c, v, st in (("ric", ric, ric_status), ("dob", dob, None))}  # fmt: skip


def test_clear_win_clear_loss_and_tie_are_judged_per_axis() -> None:
    """IAE on paper-sim: RIC 20 % lower on psi (win), 30 % higher on phi (loss); overshoot: 1 % noise (tie)."""
    noise = 1.0 + 0.01 * RNG.standard_normal(N)
    rows = paired_rows(_tables(ric={"iae": (0.8 * BASE, 1.3 * BASE), "overshoot": (BASE * noise, BASE * noise)}),
                       SECTION)  # fmt: skip
    iae = {r["axis"]: r for r in _rows(rows, metric="iae", scenario="paper-sim")}
    assert iae["psi"]["verdict"] == "yes" and iae["phi"]["verdict"] == "no"  # the other axis does not demote
    assert iae["psi"]["hi"] < -iae["psi"]["margin"] and iae["psi"]["n"] == N and iae["psi"]["failed"] == 0
    assert iae["psi"]["margin"] == pytest.approx(0.05 * np.median(BASE))
    assert iae["psi"]["diff"] == pytest.approx(-0.2 * np.median(BASE), rel=0.1)
    assert {r["verdict"] for r in _rows(rows, metric="overshoot")} == {"tie"}
    assert {r["verdict"] for r in _rows(rows, metric="ss_error")} == {"tie"}  # identical values


def test_ballast_claims_use_the_window_after_the_move() -> None:
    """Whole-run IAE favours the DOB-SMC, the window after the move the RIC-ISMC: the ballast claim says yes."""
    rows = paired_rows(_tables(ric={"iae": (1.5 * BASE, 1.5 * BASE), "after_ballast.iae": (0.5 * BASE, 0.5 * BASE)}),
                       SECTION)  # fmt: skip
    ballast = _rows(rows, key="ballast", metric="after_ballast.iae")
    assert [r["verdict"] for r in ballast] == ["yes", "yes"]
    assert ballast[0]["window"] == "after_ballast [160, 240] s" and ballast[0]["scenario"] == "paper-ballast-robust"
    assert {r["verdict"] for r in _rows(rows, key="tracking", metric="iae")} == {"no"}


def test_a_run_that_did_not_finish_counts_against_it() -> None:
    """Four in five RIC runs diverge early (their partial IAE is tiny): +inf, so the verdict is no, not yes (with
    half of them failing the median would be a coin flip: the interval would reach 0, inconclusive)."""
    status = np.array(["diverged" if i % 5 < 4 else "ok" for i in range(N)], dtype=object)
    tiny = 0.01 * BASE
    rows = paired_rows(_tables(ric={"iae": (np.where(status == "ok", BASE, tiny), BASE)}, ric_status=status),
                       SECTION)  # fmt: skip
    r = _rows(rows, metric="iae", scenario="paper-sim", axis="psi")[0]
    assert r["failed"] == 4 * N // 5 and r["n"] == N and r["median_ric"] == math.inf
    assert r["verdict"] == "no" and r["lo"] > r["margin"]


def test_the_absolute_claim_uses_the_wilson_interval_against_the_target() -> None:
    """RIC: every run tracks (40/40: Wilson lower end 0.912 >= 0.8, yes); DOB: 8 of 40 touch a stop (0.8, interval
    straddles the target: inconclusive); on phi the DOB's segments never settle (0/40: no)."""
    stop = np.where(np.arange(N) < 8, 1.5, 0.0)
    dob = {"stop_time": (stop, stop), "ss_error": (np.full(N, math.radians(0.2)), np.full(N, math.radians(3.0)))}
    tables = {(s, c): _table(s, c, v) for s in SECTION.ensembles for c, v in (("ric", None), ("dob", dob))}
    rows = robust_rows(tables, SECTION)
    ric = [r for r in rows if "RIC-ISMC" in r["claim"]]
    assert {r["verdict"] for r in rows if "RIC-ISMC" in r["claim"]} == {"yes"}
    dob_rows = {r["axis"]: r for r in rows if "DOB-SMC" in r["claim"] and r["scenario"] == "paper-sim"}
    assert dob_rows["psi"]["median_dob"] == pytest.approx(0.8) and dob_rows["psi"]["verdict"] == "inconclusive"
    assert dob_rows["phi"]["median_dob"] == 0.0 and dob_rows["phi"]["verdict"] == "no"
    assert ric[0]["lo"] == pytest.approx(0.9124, abs=1e-3) and ric[0]["margin"] == ROBUST_TARGET


def test_claim_rows_have_the_documented_columns_and_unpaired_seeds_are_refused() -> None:
    """Every row carries CLAIM_COLUMNS; ensembles of a configuration on other seeds cannot be paired."""
    rows = evaluate_claims(_tables(), [SECTION])
    assert rows and all(set(CLAIM_COLUMNS) <= set(r) for r in rows)
    # comparative: 8 metrics (tracking 2, overshoot 2, ballast 2, chattering 1 + 1) x 2 axes; absolute: 2 scenarios
    # x 2 controllers x 2 axes
    assert len(rows) == 8 * 2 + 2 * 2 * 2
    tables = _tables()
    tables[("paper-sim", "dob")] = _table("paper-sim", "dob", seeds=np.arange(N) + 1)
    with pytest.raises(ValueError, match="not paired: their seeds differ"):
        evaluate_claims(tables, [SECTION])


def test_a_section_without_a_ballast_test_has_no_ballast_claims() -> None:
    """Oracle: the role rule; a TRMS-like section (sim only) yields the sim claims and the absolute one."""
    sim_only = Section(name="s", title="", profile="x", configs={"c": ("ric", "dob")}, scenarios=("paper-sim",),
                       ensembles=("paper-sim",), sim="paper-sim")  # fmt: skip
    rows = evaluate_claims({k: v for k, v in _tables().items() if k[0] == "paper-sim"}, [sim_only])
    assert {r["key"] for r in rows} == {"tracking", "overshoot", "chatter", "robust"}
    assert {r["scenario"] for r in rows} == {"paper-sim"}


def test_units_follow_the_plant_profile() -> None:
    """Oracle: the profiles' input units (MU on the CE 150, V on the TRMS, docs/trms.md) in claims.csv's unit
    column; the angle units do not change."""
    trms = Section(name="trms", title="", profile="trms-33-220", configs={"c": ("ric", "dob")},
                   scenarios=("trms-paper-sim",), ensembles=("trms-paper-sim",), sim="trms-paper-sim")  # fmt: skip
    trms_tables = {("trms-paper-sim", c): _table("trms-paper-sim", c) for c in ("ric", "dob")}
    for sec, tables, unit in ((SECTION, _tables(), "MU"), (trms, trms_tables, "V")):
        rows = paired_rows(tables, sec)
        assert {r["unit"] for r in rows if r["metric"] == "hf_rms"} == {unit}
        assert {r["unit"] for r in rows if r["metric"] == "iae"} == {"rad*s"}
