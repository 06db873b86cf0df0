"""The built wheel: what ``pip install ricsmc`` gives a user, installed into a fresh venv.

Oracles: the package's one version source (``ricsmc.__version__``), which the wheel's metadata and
``ricsmc --version`` must both report; the shipped scenarios, which a run of the installed command must find
(package data); the LICENSE named by ``license-files``. The fresh venv gets the wheel without dependencies and
borrows them from the test's own environment through ``PYTHONPATH`` (the editable install's path hook is a
``.pth`` file, which ``PYTHONPATH`` does not run), so ``import ricsmc`` resolves to the wheel alone.
"""

from __future__ import annotations

import subprocess
import sys
import sysconfig
import venv
import zipfile
from pathlib import Path

import ricsmc

ROOT = Path(__file__).resolve().parents[1]


def test_the_wheel_installs_into_a_fresh_venv_and_runs(tmp_path):
    dist = tmp_path / "dist"
    subprocess.run([sys.executable, "-m", "pip", "wheel", "--no-deps", "--no-build-isolation", "-q", "-w", str(dist),
                    str(ROOT)], check=True, capture_output=True, timeout=600)  # fmt: skip
    (whl,) = dist.glob("ricsmc-*.whl")
    assert whl.name.startswith(f"ricsmc-{ricsmc.__version__}-")
    names = zipfile.ZipFile(whl).namelist()
    assert "ricsmc/scenarios/paper-sim.toml" in names and "ricsmc/scenarios/controllers.toml" in names
    assert any(n.endswith("licenses/LICENSE") for n in names), names
    env_dir = tmp_path / "venv"
    venv.create(env_dir, with_pip=True)
    bindir = env_dir / "bin"
    subprocess.run([bindir / "python", "-m", "pip", "install", "--no-deps", "-q", str(whl)], check=True,
                   capture_output=True, timeout=600)  # fmt: skip
    env = {"PYTHONPATH": sysconfig.get_paths()["purelib"], "PATH": f"{bindir}:/usr/bin:/bin", "HOME": str(tmp_path)}
    where = subprocess.run([bindir / "python", "-c", "import ricsmc; print(ricsmc.__file__)"], env=env, check=True,
                           capture_output=True, text=True).stdout.strip()  # fmt: skip
    assert where.startswith(str(env_dir)), where
    out = subprocess.run([bindir / "ricsmc", "--version"], env=env, capture_output=True, text=True, timeout=120)
    assert out.returncode == 0 and out.stdout.strip() == f"ricsmc {ricsmc.__version__}", out
    run = subprocess.run([bindir / "ricsmc", "run", "nominal", "--set", "duration=0.5", "-o", str(tmp_path / "o")],
                         env=env, capture_output=True, text=True, timeout=600)  # fmt: skip
    assert run.returncode == 0, run.stderr
    assert (tmp_path / "o" / "nominal__ric-ismc-tuned.parquet").is_file()
