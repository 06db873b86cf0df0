"""The faults of the robustness review, reproduced: every malformed input is a ConfigError naming the field.

Oracle of every test here: the input contract (docs/robustness.md, STYLE.md "Errors are API"): a malformed
input raises :class:`ricsmc.ConfigError` whose message names the field (dotted path) and, for a value, the
allowed range; a physically impossible combination is rejected before simulating.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from ricsmc import ConfigError, load_scenario
from ricsmc.cli import parse_overrides
from ricsmc.sim import resources
from ricsmc.sim.simulator import prepare


def _file(tmp_path, text: str | bytes, name: str = "s.toml"):
    f = tmp_path / name
    f.write_bytes(text.encode() if isinstance(text, str) else text)
    return f


# --- base chains -----------------------------------------------------------------------------------
def test_base_that_is_the_file_itself_is_a_cycle(tmp_path):
    f = _file(tmp_path, 'base = "s.toml"\n')
    with pytest.raises(ConfigError, match=r"base chain has a cycle: .*s\.toml -> .*s\.toml"):
        load_scenario(f)


def test_base_cycle_between_two_files(tmp_path):
    _file(tmp_path, 'base = "b.toml"\n', "a.toml")
    _file(tmp_path, 'base = "a.toml"\n', "b.toml")
    with pytest.raises(ConfigError, match=r"base chain has a cycle: .*a\.toml -> .*b\.toml -> .*a\.toml"):
        load_scenario(tmp_path / "a.toml")


def test_relative_base_and_csv_path_resolve_against_the_including_file(tmp_path, monkeypatch):
    """Documented: a relative ``base`` or ``csv_path`` is relative to the file that sets it, not the cwd."""
    (tmp_path / "lib").mkdir()
    (tmp_path / "elsewhere").mkdir()
    _file(tmp_path / "lib", "t,value_deg\n0,0\n1,5\n", "ref.csv")
    _file(tmp_path / "lib", 'base = "nominal"\nduration = 2.0\n[reference.psi]\nkind = "csv"\ncsv_path = "ref.csv"\n',
          "base.toml")  # fmt: skip
    (tmp_path / "runs").mkdir()
    f = _file(tmp_path / "runs", 'base = "../lib/base.toml"\n')
    monkeypatch.chdir(tmp_path / "elsewhere")
    sc = load_scenario(f)
    assert sc.duration == 2.0
    assert sc.reference.psi.csv_path == str(tmp_path / "lib" / "ref.csv")
    prepare(sc)  # the CSV is found


def test_base_must_be_a_string(tmp_path):
    with pytest.raises(ConfigError, match=r"^base must be a string .*got 5$"):
        load_scenario(_file(tmp_path, "base = 5\n"))


# --- encodings and file types ------------------------------------------------------------------------
def test_latin1_file_is_rejected_naming_the_file(tmp_path):
    with pytest.raises(ConfigError, match=r"scenario file .* is not UTF-8 text \(byte 11\)"):
        load_scenario(_file(tmp_path, 'name = "caf\xe9"\n'.encode("latin-1")))


def test_utf8_bom_is_accepted(tmp_path):
    sc = load_scenario(_file(tmp_path, '\ufeffbase = "nominal"\nname = "bom"\n'.encode()))
    assert sc.name == "bom"


def test_a_log_given_as_scenario_is_rejected(tmp_path):
    f = _file(tmp_path, b"PAR1\x00\x01binary", "run.parquet")
    with pytest.raises(ConfigError, match=r"scenario file .*run\.parquet' is a log"):
        load_scenario(str(f))


def test_binary_file_with_toml_suffix_is_rejected(tmp_path):
    with pytest.raises(ConfigError, match=r"is not a text file \(it contains NUL bytes\)"):
        load_scenario(_file(tmp_path, b"\x00\x01\x02"))


def test_reference_csv_pointing_at_a_binary_file(tmp_path):
    _file(tmp_path, b"\x89PNG\r\n\x1a\n\x00\x00", "ref.csv")
    f = _file(tmp_path, 'base = "nominal"\n[reference.psi]\nkind = "csv"\ncsv_path = "ref.csv"\n')
    with pytest.raises(ConfigError, match=r"reference\.psi\.csv_path .* is not a text file"):
        prepare(load_scenario(f))


# --- overflows and nesting ---------------------------------------------------------------------------
def test_integer_of_401_digits_names_the_range(tmp_path):
    with pytest.raises(ConfigError, match=r"duration must be in \(0, 100000\] s, got an integer of about 401 digits"):
        load_scenario(_file(tmp_path, "duration = 1" + "0" * 400 + "\n"))


def test_integer_of_5000_digits_names_the_line_and_key(tmp_path):
    with pytest.raises(ConfigError, match=r"cannot be parsed: line 2 \(seed\): an integer has more digits"):
        load_scenario(_file(tmp_path, 'base = "nominal"\nseed = ' + "7" * 5000 + "\n"))


def test_arrays_nested_1000_deep(tmp_path):
    with pytest.raises(ConfigError, match=r"scenario file .*nest"):
        load_scenario(_file(tmp_path, "x = " + "[" * 1000 + "]" * 1000 + "\n"))


@pytest.mark.parametrize(
    ("items", "match"),
    [
        (["seed=" + "9" * 5000], r"--set seed: the value cannot be parsed: .*more digits"),
        (["x=" + "[" * 1000 + "]" * 1000], r"--set x: the value cannot be parsed: tables or arrays nest"),
        (["duration=1\nTs=0.5"], r"--set duration: the value must be on one line"),
        (["novalue"], r"--set expects KEY=VALUE, got 'novalue'"),
    ],
)
def test_set_values_that_tomllib_cannot_parse(items, match):
    with pytest.raises(ConfigError, match=match):
        parse_overrides(items)


def test_overrides_nested_deeper_than_the_limit():
    deep: dict = {}
    node = deep
    for _ in range(100):
        node["a"] = {}
        node = node["a"]
    with pytest.raises(ConfigError, match=r"^overrides nests tables or arrays deeper than"):
        load_scenario("nominal", deep)


# --- wrong types at tables ---------------------------------------------------------------------------
@pytest.mark.parametrize(
    ("text", "match"),
    [
        ("controllers = 5\n", r"^controllers must be a table, got 5$"),
        ("[controllers]\nric-ismc = 5\n", r"^controllers\.ric-ismc must be a table with a kind, got 5$"),
        ("plant = [1, 2]\n", r"^plant must be a table"),
        ('[controllers.x]\nkind = "lqr-typo"\n', r"^controllers\.x\.kind must be one of ric-ismc, .*open-loop"),
    ],
)
def test_wrong_types_at_tables(tmp_path, text, match):
    with pytest.raises(ConfigError, match=match):
        load_scenario(_file(tmp_path, text))


# --- physically impossible or absurd combinations -----------------------------------------------------
def test_zero_propeller_curves():
    with pytest.raises(ConfigError, match=r"plant\.a1 and plant\.b1 must not both be 0"):
        load_scenario("nominal", {"plant": {"a1": 0.0, "b1": 0.0}})


def test_subnormal_sample_time():
    with pytest.raises(ConfigError, match=r"^Ts must be in \[1e-05, 0\.1\] s, got 5e-324$"):
        load_scenario("nominal", {"Ts": 5e-324})


def test_zero_samples():
    with pytest.raises(ConfigError, match=r"^duration must be at least one sample time \(Ts = 0\.001 s\)"):
        load_scenario("nominal", {"duration": 1e-9})


def test_memory_estimate_above_the_machine_is_rejected_before_simulating(monkeypatch):
    """Oracle: the estimate rows * bytes_per_row (rows = ceil(N / log_every)) against the available memory;
    the documented maximum duration at Ts = 1 ms and full rate needs 1e8 rows."""
    sc = load_scenario("nominal", {"duration": 100000.0})
    rows = 100_000_000
    assert resources.log_rows(sc, 1) == rows
    assert resources.estimate_bytes(sc, 1) == rows * resources.bytes_per_row(sc)
    monkeypatch.setattr(resources, "available_memory", lambda: 8 << 30)
    with pytest.raises(ConfigError, match=r"duration / \(Ts \* log_every\) = 100000 s / \(0\.001 s \* 1\) = 1e\+08 "
                       r"logged rows need about .* GB .* set log_every >= \d+"):  # fmt: skip
        prepare(sc)
    need = resources.estimate_bytes(sc, 1)
    every = math.ceil(need / (resources.MEMORY_FRACTION * (8 << 30))) + 1
    resources.check_memory(sc, every, available=8 << 30)  # the advised log_every fits


def test_grid_index_matches_searchsorted_on_the_grid():
    """Oracle: cross-implementation. The metrics plan's index arithmetic equals np.searchsorted on the explicit
    grid k Ts that it no longer builds (a 1e9-period run would need 8 GB for it)."""
    from ricsmc.metrics import _grid_index

    rng = np.random.default_rng(5)
    for ts in (1e-3, 1e-5, 0.1, 3e-3, 7e-4):
        for n in (1, 2, 7, 1000, 4097):
            grid = np.arange(n) * ts
            for s in [*rng.uniform(-1.0, 1.1 * n * ts, 30), *(grid[rng.integers(0, n, 10)]), 0.0, n * ts]:
                assert _grid_index(n, ts, float(s)) == int(np.searchsorted(grid, s, side="left")), (n, ts, s)


@pytest.mark.parametrize(
    ("ref", "match"),
    [
        ({"values_deg": []}, r"^reference\.phi\.values_deg must have at least one element$"),
        ({"kind": "steps", "times": [], "values_deg": []}, r"^reference\.phi\.values_deg must have at least one"),
        ({"kind": "steps", "times": [0.0], "values_deg": [1.0, 2.0]}, r"^reference\.phi\.times and .* equal length"),
    ],
)
def test_empty_reference_levels_found_by_the_fuzzer(ref, match):
    """Regression of a fuzz find: an empty values_deg reached values_deg[0] (IndexError) in the reference."""
    with pytest.raises(ConfigError, match=match):
        load_scenario("nominal", {"reference": {"phi": ref}})
