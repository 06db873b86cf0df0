"""The compiled-kernel cache never runs stale (ricsmc._jit; docs/architecture.md, "Compiled kernels ...").

Each test names its oracle in its docstring. The package is copied to a temporary folder and run in
subprocesses (``PYTHONPATH`` = the copy, ``RICSMC_CACHE_DIR`` = a temporary folder), so that editing the copy
never touches the worktree and the cache starts empty. Cache hits are read from the cache folder's contents
(files, sizes, modification stamps, hashes) and from numba's own per-dispatcher hit/miss counters, never
from timing.
"""

from __future__ import annotations

import hashlib
import json
import math
import os
import shutil
import subprocess
import sys
import textwrap
from pathlib import Path

import numpy as np
import pytest

import ricsmc
from ricsmc.laws._spec import D_DHAT, D_SIGMA, D_TAU
from ricsmc.plants.ce150 import CE150Params

# a short closed loop of the paper-literal law (50): sgn switching from t = 0 (the elevation starts with
# sigma != 0 after the bumpless preload, see tests/test_controller.py)
_CHILD = textwrap.dedent(
    """
    import json
    import sys
    from pathlib import Path

    import numpy as np

    import ricsmc
    from ricsmc._jit import fingerprint, kernel_module
    from ricsmc.scenario import load_scenario
    from ricsmc.sim.simulator import simulate

    expected_root = Path(sys.argv[2]).resolve()
    assert expected_root in Path(ricsmc.__file__).resolve().parents, ricsmc.__file__
    res = simulate(load_scenario("nominal", {"duration": 0.05}), "ric-ismc")
    km = kernel_module("ricsmc.plants.ce150", "ricsmc.laws.ric_ismc")
    np.savez(sys.argv[1], u=res.u, diag=res.diag, x=res.x)
    print(json.dumps({
        "fingerprint": fingerprint(),
        "module_file": str(Path(km.__file__).resolve()),
        "module_cache_flag": bool(km.CACHE),
        "hits": int(sum(km.run_chunk.stats.cache_hits.values())),
        "misses": int(sum(km.run_chunk.stats.cache_misses.values())),
    }))
    """
)


def _start(src: Path, cache: Path, out: Path, **env_extra: str) -> tuple[subprocess.Popen, Path]:
    """Start the child against the package copy under ``src`` (``PYTHONPATH``), with its own cache folder."""
    env = {k: v for k, v in os.environ.items() if not k.startswith("NUMBA_")}
    env["PYTHONPATH"] = os.pathsep.join([str(src)] + ([os.environ["PYTHONPATH"]] if "PYTHONPATH" in os.environ else []))
    env["RICSMC_CACHE_DIR"] = str(cache)
    env.pop("RICSMC_JIT_CACHE", None)
    env.update(env_extra)
    cmd = [sys.executable, "-c", _CHILD, str(out), str(src)]
    return subprocess.Popen(cmd, env=env, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True), out


def _finish(started: tuple[subprocess.Popen, Path]) -> dict:
    """Wait for a child; returns its metadata and arrays."""
    proc, out = started
    stdout, stderr = proc.communicate(timeout=300)
    assert proc.returncode == 0, stderr
    meta = json.loads(stdout.strip().splitlines()[-1])
    with np.load(out) as data:
        meta.update({k: data[k] for k in data.files})
    return meta


def _run(src: Path, cache: Path, out: Path, **env_extra: str) -> dict:
    return _finish(_start(src, cache, out, **env_extra))


def _snapshot(root: Path) -> dict[str, tuple[int, int, str]]:
    """Every file under ``root``: (size, mtime_ns, sha256). A rewritten or added file changes the snapshot."""
    if not root.exists():
        return {}
    out = {}
    for f in sorted(p for p in root.rglob("*") if p.is_file()):
        st = f.stat()
        out[f.relative_to(root).as_posix()] = (st.st_size, st.st_mtime_ns, hashlib.sha256(f.read_bytes()).hexdigest())
    return out


def _edit_switching(src: Path) -> None:
    """In the copy, make sgn() of ``synthesis/surface.switching`` return 0 (the switching term of (31) vanishes)."""
    f = src / "ricsmc" / "synthesis" / "surface.py"
    text = f.read_text()
    for old in ("            return 1.0\n", "            return -1.0\n"):
        assert text.count(old) == 1, old
        text = text.replace(old, "            return 0.0\n")
    f.write_text(text)


@pytest.fixture(scope="module")
def cache_runs(tmp_path_factory):
    """Warm run, unchanged rerun, then an edit of an inlined helper and a rerun; all on one cache folder."""
    base = tmp_path_factory.mktemp("jitcache")
    src = base / "src"
    shutil.copytree(
        Path(ricsmc.__file__).resolve().parent, src / "ricsmc", ignore=shutil.ignore_patterns("__pycache__")
    )
    cache = base / "cache"
    runs: dict = {"src": src, "cache": cache, "cache_off": base / "cache-off"}
    # the RICSMC_JIT_CACHE=0 run of the same (unedited) code compiles alongside the warm run
    off = _start(src, runs["cache_off"], base / "off.npz", RICSMC_JIT_CACHE="0")
    runs["warm"] = _run(src, cache, base / "warm.npz")
    runs["off"] = _finish(off)
    runs["snap_warm"] = _snapshot(cache)
    runs["again"] = _run(src, cache, base / "again.npz")
    runs["snap_again"] = _snapshot(cache)
    _edit_switching(src)
    runs["edited"] = _run(src, cache, base / "edited.npz")
    runs["snap_edited"] = _snapshot(cache)
    return runs


def test_warm_run_writes_the_generated_module_under_the_fingerprint(cache_runs):
    """Oracle: the documented layout: ``$RICSMC_CACHE_DIR/jit/<fingerprint>/`` holds the generated module and
    numba's cache index of its compiled loop; the first run compiles (a numba cache miss)."""
    warm, cache = cache_runs["warm"], cache_runs["cache"]
    folder = cache / "jit" / warm["fingerprint"]
    assert Path(warm["module_file"]).parent == folder.resolve()
    assert warm["module_cache_flag"] is True
    assert warm["misses"] >= 1 and warm["hits"] == 0
    names = list(cache_runs["snap_warm"])
    assert any(n.endswith(".nbi") and "run_chunk" in n for n in names), names
    assert all(n.startswith(f"jit/{warm['fingerprint']}/") for n in names), names


def test_unchanged_rerun_reuses_the_cache(cache_runs):
    """Oracle: cache folder contents. A rerun of the unchanged package writes nothing: every file (the
    generated module and numba's index and data) keeps its size, stamp and bytes; numba reports a cache hit
    and no compilation; the result is bit-identical."""
    warm, again = cache_runs["warm"], cache_runs["again"]
    assert again["fingerprint"] == warm["fingerprint"]
    assert again["module_file"] == warm["module_file"]
    assert cache_runs["snap_again"] == cache_runs["snap_warm"]
    assert again["hits"] >= 1 and again["misses"] == 0
    for key in ("u", "diag", "x"):
        assert np.array_equal(again[key], warm[key]), key


def test_edit_to_an_inlined_helper_is_seen(cache_runs):
    """Oracle: the edit itself. ``switching`` (synthesis/surface.py) is inlined into the law and so into the
    cached loop of another file. After making its sgn return 0, the rerun compiles anew into a new
    fingerprint folder (the old folder untouched), although the generated module's text is unchanged, and
    behaves as edited: at the first period (same state in both runs) the commanded elevation torque
    loses exactly the switching term -eta2 sgn(sigma0) of (31), eta2 = a_n lambda2 = a_psi * 4 (preset)."""
    warm, edited = cache_runs["warm"], cache_runs["edited"]
    assert edited["fingerprint"] != warm["fingerprint"]
    assert Path(edited["module_file"]).parent.name == edited["fingerprint"]
    assert Path(edited["module_file"]).read_text() == Path(warm["module_file"]).read_text()
    assert edited["misses"] >= 1 and edited["hits"] == 0
    old = {k: v for k, v in cache_runs["snap_edited"].items() if k.startswith(f"jit/{warm['fingerprint']}/")}
    assert old == cache_runs["snap_warm"]
    sigma0 = warm["diag"][0, 0, D_SIGMA]
    assert sigma0 != 0.0 and edited["diag"][0, 0, D_SIGMA] == sigma0
    assert edited["diag"][0, 0, D_DHAT] == warm["diag"][0, 0, D_DHAT]
    eta2 = CE150Params().a_psi * 4.0
    delta = warm["diag"][0, 0, D_TAU] - edited["diag"][0, 0, D_TAU]
    assert delta == pytest.approx(-eta2 * math.copysign(1.0, sigma0), rel=1e-9)
    assert not np.array_equal(edited["u"], warm["u"])


def test_jit_cache_off_compiles_without_writing_and_runs_the_code_on_disk(cache_runs):
    """Oracle: documented switch ``RICSMC_JIT_CACHE=0`` and a fresh compilation as the second implementation.
    With it, nothing is written under ``RICSMC_CACHE_DIR``, numba neither hits nor writes a cache, the module
    is generated outside the cache folder, and the result equals the cached (warm) run of the same code
    bit for bit."""
    off, empty = cache_runs["off"], cache_runs["cache_off"]
    assert _snapshot(empty) == {}
    assert off["module_cache_flag"] is False
    assert off["hits"] == 0
    assert empty.resolve() not in Path(off["module_file"]).parents
    assert cache_runs["cache"].resolve() not in Path(off["module_file"]).parents
    assert off["fingerprint"] == cache_runs["warm"]["fingerprint"]
    for key in ("u", "diag", "x"):
        assert np.array_equal(off[key], cache_runs["warm"][key]), key
