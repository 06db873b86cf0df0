"""Mutation score of ricsmc's modules with Cosmic Ray: which generated faults does the test suite let through?

``tools/mutate.py`` replays hand-picked faults (the bugs we have had or feared). This tool asks the wider
question with a maintained mutation tool, `Cosmic Ray <https://cosmic-ray.readthedocs.io>`_: every operator of
its catalogue (arithmetic and comparison operators swapped, numbers nudged, conditions negated, loops skipped,
...) at every site of the chosen modules.

For one run the tool

1. copies ``src/``, ``tests/``, ``tools/``, ``docs/`` and ``pyproject.toml`` of the checkout to a temporary
   folder (the checkout is never modified: Cosmic Ray mutates the copy in place and restores it after each
   mutant);
2. lists the mutants with Cosmic Ray's ``init`` into a session database (``session.sqlite``, Cosmic Ray's own
   format: ``cr-report``, ``cr-html`` and ``cr-rate`` read it);
3. runs the module's tests unmutated (the baseline must pass, otherwise every mutant would look killed) and
   sets the per-mutant timeout to 3 x the baseline + 60 s;
4. runs the mutants in a seeded random order with Cosmic Ray's ``mutate_and_test`` (tests in a subprocess,
   ``PYTHONPATH`` at the copy's ``src``, ``RICSMC_CACHE_DIR`` in the temporary folder) until ``--budget``
   seconds or ``--max`` mutants are spent, writing each result to the database as it comes;
5. writes ``survivors.md``: the score per module (killed / run, with the mutants not run counted apart) and
   every surviving mutant's diff, and ``score.json``.

Compiled code: numba kernels are mutated at source level like any Python. The kernel cache of
:mod:`ricsmc._jit` is keyed by a fingerprint of every source file, so a mutant never runs a stale kernel; a
mutant that numba cannot compile fails its tests (killed). A timeout counts as killed (Cosmic Ray's rule).

Usage::

    .venv/bin/python tools/mutation_score.py metrics                # a group of modules (see --list)
    .venv/bin/python tools/mutation_score.py src/ricsmc/status.py --tests tests/test_status.py --max 20
    .venv/bin/python tools/mutation_score.py all --budget 7200 --out out/mutation-all
    make mutate MODULE=actuator BUDGET=900

A survivor is either a gap of the suite (write the test that kills it, then rerun) or an equivalent mutant
(argue it in one line in docs/testing.md, "Mutation score").
"""

from __future__ import annotations

import argparse
import importlib.metadata
import json
import os
import random
import signal
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(Path(__file__).resolve().parent))
from mutate import _check_import, _copy_tree, _env  # noqa: E402  (the same snapshot, environment, check)

#: module groups of issue 16: source files under src/ricsmc and the tests that are their oracles
GROUPS: dict[str, tuple[tuple[str, ...], tuple[str, ...]]] = {
    "kernels": (("plants/ce150.py", "plants/trms.py", "plants/_stops.py", "plants/_profile.py"),
                ("tests/test_oracles_plant.py", "tests/test_plant.py", "tests/test_trms.py")),
    "laws": (("laws/ric_ismc.py", "laws/ric_ismc_aware.py", "laws/dob_smc.py", "synthesis/surface.py",
              "synthesis/observer.py"),
             ("tests/test_oracles_laws.py", "tests/test_robust_law.py", "tests/test_ric_ismc_aware.py",
              "tests/test_controller.py", "tests/test_oracles_baselines.py")),
    "actuator": (("actuator.py",), ("tests/test_oracles_baselines.py", "tests/test_oracles_laws.py")),
    "metrics": (("metrics.py", "blocks/metrics_kernel.py"), ("tests/test_oracles_metrics.py", "tests/test_metrics.py")),
    "verdicts": (("report/verdicts.py", "report/claims.py", "status.py"),
                 ("tests/test_verdicts.py", "tests/test_claims.py", "tests/test_report_vertices.py",
                  "tests/test_status.py")),
    "ident": (("ident/_objective.py",),
              ("tests/test_ident.py", "tests/test_ident_units.py", "tests/test_oracles_metrics.py")),
    "linearize": (("linearize.py",), ("tests/test_linearize.py",)),
    "rt-safety": (("rt/safety.py", "rt/watchdog.py"),
                  ("tests/test_rt_loop.py", "tests/test_rt_cli.py", "tests/test_rt_mf624.py",
                   "tests/test_rt_plugin_backend.py")),
    "sizing": (("synthesis/design.py",), ("tests/test_sizing.py", "tests/test_design.py")),
}  # fmt: skip


def resolve(target: str, tests: list[str] | None) -> tuple[list[str], list[str]]:
    """(source files relative to the project root, test files) of a group name, ``all`` or a path."""
    if target == "all":
        mods = [f"src/ricsmc/{m}" for g in GROUPS.values() for m in g[0]]
        files = sorted({t for g in GROUPS.values() for t in g[1]})
        return mods, tests or files
    if target in GROUPS:
        mods, files = GROUPS[target]
        return [f"src/ricsmc/{m}" for m in mods], tests or list(files)
    path = Path(target)
    rel = path.resolve().relative_to(ROOT).as_posix() if path.is_absolute() else path.as_posix()
    if not (ROOT / rel).is_file() or not rel.startswith("src/ricsmc/") or not rel.endswith(".py"):
        raise SystemExit(f"MODULE must be a group ({', '.join(GROUPS)}, all) or a .py file under src/ricsmc, "
                         f"got {target!r}")  # fmt: skip
    if not tests:
        for mods, files in GROUPS.values():
            if rel.removeprefix("src/ricsmc/") in mods:
                return [rel], list(files)
        raise SystemExit(f"{rel} is in no group: name its tests with --tests")
    return [rel], tests


def annotation_spans(path: Path) -> list[tuple[tuple[int, int], tuple[int, int]]]:
    """(start, end) positions (line, column) of every type annotation of a module.

    Mutants inside annotations are equivalent in ricsmc: every module starts with ``from __future__ import
    annotations``, so annotations are never evaluated (checked here: a module without it gets no spans)."""
    import ast

    tree = ast.parse(path.read_text(encoding="utf-8"))
    future = any(isinstance(n, ast.ImportFrom) and n.module == "__future__" and
                 any(a.name == "annotations" for a in n.names) for n in tree.body)  # fmt: skip
    if not future:
        return []
    spans = []
    for node in ast.walk(tree):
        anns = []
        if isinstance(node, (ast.FunctionDef, ast.AsyncFunctionDef)):
            args = node.args
            anns = [a.annotation for a in (*args.posonlyargs, *args.args, *args.kwonlyargs, args.vararg,
                                           args.kwarg) if a is not None and a.annotation is not None]  # fmt: skip
            if node.returns is not None:
                anns.append(node.returns)
        elif isinstance(node, ast.AnnAssign):
            anns = [node.annotation]
        spans += [((a.lineno, a.col_offset), (a.end_lineno, a.end_col_offset)) for a in anns]
    return spans


def _in_spans(pos: tuple[int, int], spans: list) -> bool:
    return any(lo <= tuple(pos) < hi for lo, hi in spans)


def _summary(db, copy: Path, modules: list[str], in_annotations: set[str]) -> dict:
    """Per module: mutants listed, inside annotations (not run), run, killed, survived (with diffs), incompetent."""
    out = {m: {"mutants": 0, "run": 0, "killed": 0, "survived": [], "incompetent": 0, "annotations": 0}
           for m in modules}  # fmt: skip
    root = copy.resolve()
    items = {w.job_id: w for w in db.work_items}  # one query; each access of db.work_items is another

    def module_of(item) -> str:  # noqa: ANN001
        return Path(item.mutations[0].module_path).resolve().relative_to(root).as_posix()

    for job_id, item in items.items():
        s = out[module_of(item)]
        s["mutants"] += 1
        s["annotations"] += job_id in in_annotations
    for job_id, res in db.results:
        item = items[job_id]
        mut = item.mutations[0]
        s = out[module_of(item)]
        if res.worker_outcome.value in ("no-test", "skipped"):
            continue
        s["run"] += 1
        if res.test_outcome is not None and res.test_outcome.value == "survived":
            s["survived"].append({"job": job_id, "operator": mut.operator_name, "line": mut.start_pos[0],
                                  "diff": res.diff or ""})  # fmt: skip
        elif res.test_outcome is not None and res.test_outcome.value == "incompetent":
            s["incompetent"] += 1
        else:
            s["killed"] += 1
    return out


def markdown(summary: dict, meta: dict) -> str:
    lines = [f"# Mutation score ({meta['date']}, Cosmic Ray {meta['cosmic_ray']}, seed {meta['seed']})", "",
             f"Tests: {', '.join(meta['tests'])}. Baseline {meta['baseline_s']:.0f} s, timeout "
             f"{meta['timeout_s']:.0f} s per mutant, {meta['elapsed_s']:.0f} s spent of a budget of "
             f"{meta['budget_s']:.0f} s.", "",
             "Mutants inside type annotations are not run (equivalent: never evaluated, `from __future__ import "
             "annotations`).", "",
             "| module | mutants | in annotations | run | killed | survived | incompetent | score (killed / run) |",
             "|---|---|---|---|---|---|---|---|"]  # fmt: skip
    for mod, s in summary.items():
        score = f"{s['killed'] / s['run']:.1%}" if s["run"] else "-"
        lines.append(f"| {mod} | {s['mutants']} | {s['annotations']} | {s['run']} | {s['killed']} | "
                     f"{len(s['survived'])} | "
                     f"{s['incompetent']} | {score} |")  # fmt: skip
    for mod, s in summary.items():
        if not s["survived"]:
            continue
        lines += ["", f"## Survivors in {mod}", ""]
        for sv in sorted(s["survived"], key=lambda v: v["line"]):
            lines += [f"### line {sv['line']}: {sv['operator']} (job {sv['job'][:8]})", "", "```diff",
                      sv["diff"].strip(), "```", ""]  # fmt: skip
    return "\n".join(lines) + "\n"


def run(modules: list[str], tests: list[str], budget: float, max_mutants: int | None, seed: int, out: Path,
        keep: bool = False) -> dict:  # fmt: skip
    """Mutate ``modules`` in a copy of the checkout and run ``tests`` on each mutant; returns the summary."""
    import cosmic_ray
    import cosmic_ray.commands
    from cosmic_ray.mutating import mutate_and_test
    from cosmic_ray.testing import run_tests
    from cosmic_ray.work_db import WorkDB, use_db

    out = out.resolve()  # the run changes into the copy
    out.mkdir(parents=True, exist_ok=True)
    t_start = time.monotonic()
    tmp = tempfile.TemporaryDirectory(prefix="ricsmc-cr-")
    copy = Path(tmp.name) / "tree"
    copy.mkdir()
    _copy_tree(copy, ROOT)
    cache = Path(tmp.name) / "cache"
    saved_env, saved_cwd = dict(os.environ), os.getcwd()
    # Cosmic Ray's test runs inherit this process's environment: the same one tools/mutate.py gives its runs
    env = _env(copy, cache)
    env["RICSMC_PROGRESS_S"] = "0"
    os.environ.clear()
    os.environ.update(env)
    os.chdir(copy)
    db_path = out / "session.sqlite"
    if db_path.exists():
        db_path.unlink()
    cmd = f"{sys.executable} -m pytest -x -q -p no:cacheprovider --no-header " + " ".join(tests)
    try:
        _check_import(copy, env)
        t0 = time.monotonic()
        outcome, output = run_tests(cmd, 3600.0)
        baseline = time.monotonic() - t0
        if outcome.value != "survived":
            raise SystemExit(f"the unmutated tests fail, so every mutant would look killed:\n{output[-3000:]}")
        timeout = 3.0 * baseline + 60.0
        with use_db(str(db_path), WorkDB.Mode.create) as db:
            cosmic_ray.commands.init([copy / m for m in modules], db, {})
            spans = {copy / m: annotation_spans(copy / m) for m in modules}
            pending, in_annotations = [], set()
            for w in sorted(db.pending_work_items, key=lambda w: w.job_id):
                m = w.mutations[0]
                if _in_spans(m.start_pos, spans[Path(m.module_path)]):
                    in_annotations.add(w.job_id)  # left pending in the database: cr-report counts them so
                else:
                    pending.append(w)
            random.Random(seed).shuffle(pending)
            n_run = 0
            for item in pending:
                if max_mutants is not None and n_run >= max_mutants:
                    break
                if time.monotonic() - t_start > budget:
                    break
                res = mutate_and_test(item.mutations, cmd, timeout)
                db.set_result(item.job_id, res)
                n_run += 1
                tag = res.test_outcome.value if res.test_outcome is not None else res.worker_outcome.value
                m = item.mutations[0]
                print(f"[{n_run}/{len(pending)}] {Path(m.module_path).name}:{m.start_pos[0]} {m.operator_name}: "
                      f"{tag}", flush=True)  # fmt: skip
            summary = _summary(db, copy, modules, in_annotations)
    finally:
        os.chdir(saved_cwd)
        os.environ.clear()
        os.environ.update(saved_env)
        if keep:
            print(f"copy kept at {copy}")
        else:
            tmp.cleanup()
    meta = {"date": time.strftime("%Y-%m-%d"), "cosmic_ray": importlib.metadata.version("cosmic-ray"),
            "seed": seed, "tests": tests, "baseline_s": baseline, "timeout_s": timeout,
            "elapsed_s": time.monotonic() - t_start, "budget_s": budget}  # fmt: skip
    (out / "survivors.md").write_text(markdown(summary, meta), encoding="utf-8")
    (out / "score.json").write_text(json.dumps({"meta": meta, "modules": summary}, indent=1), encoding="utf-8")
    return summary


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("module", nargs="?", default="all", help="a group (see --list), 'all', or a .py file")
    ap.add_argument("--tests", nargs="+", help="test files (default: the group's oracle tests)")
    ap.add_argument("--budget", type=float, default=1800.0, help="wall-clock seconds for the whole run")
    ap.add_argument("--max", type=int, default=None, dest="max_mutants", help="at most this many mutants")
    ap.add_argument("--seed", type=int, default=0, help="seed of the order in which mutants run")
    ap.add_argument("--out", type=Path, default=None, help="output folder (default out/mutation/MODULE)")
    ap.add_argument("--keep", action="store_true", help="keep the mutated copy's folder")
    ap.add_argument("--list", action="store_true", help="list the groups and exit")
    a = ap.parse_args(argv)
    if a.list:
        for name, (mods, tests) in GROUPS.items():
            print(f"{name}: {', '.join(mods)}  [tests: {', '.join(tests)}]")
        return 0
    if a.budget <= 0:
        raise SystemExit(f"--budget must be > 0 s, got {a.budget:g}")
    if a.max_mutants is not None and a.max_mutants < 1:
        raise SystemExit(f"--max must be >= 1, got {a.max_mutants}")
    # SIGTERM ends the run like Ctrl-C: the copy is removed and the session database keeps every finished mutant
    signal.signal(signal.SIGTERM, lambda *_: sys.exit(143))
    modules, tests = resolve(a.module, a.tests)
    out = a.out or ROOT / "out" / "mutation" / Path(a.module).stem
    summary = run(modules, tests, a.budget, a.max_mutants, a.seed, out, a.keep)
    for mod, s in summary.items():
        print(f"{mod}: {s['killed']} killed of {s['run']} run ({s['mutants']} listed), "
              f"{len(s['survived'])} survived, {s['incompetent']} incompetent")  # fmt: skip
    print(f"report: {out / 'survivors.md'}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
