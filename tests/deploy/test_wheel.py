"""The wheel is whole: built from this checkout's sources, installed into a fresh virtual environment
outside the checkout, its ``axleload serve`` serves the dashboard (the page, every JavaScript module it
loads, Plotly) and runs the baseline preset to ``successful`` (``smoke.py``).

The dependencies come from the package index (pip's cache makes a second run quick). Times go to
``out/deploy/wheel.json``.
"""
from __future__ import annotations

import json
import os
import shutil
import subprocess
import sys
import time
import zipfile
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[2]
HERE = Path(__file__).resolve().parent
#: What the wheel is built from (a copy: a build in the checkout would leave build/ behind, and a stale
#: build/ would put modules that no longer exist into the next wheel).
SOURCES = ("core", "app", "static", "pyproject.toml", "setup.py", "README.md")
REPORT = ROOT / "out" / "deploy" / "wheel.json"


def _run(cmd: list, timeout: float = 900, **kw) -> subprocess.CompletedProcess:
    done = subprocess.run([str(c) for c in cmd], capture_output=True, text=True, timeout=timeout, **kw)
    if done.returncode != 0:
        pytest.fail(f"{' '.join(map(str, cmd[:4]))} ... exited with {done.returncode}:\n"
                    f"{(done.stdout + done.stderr)[-6000:]}", pytrace=False)
    return done


def _expected_files() -> set[str]:
    """Every file the installed package needs, as wheel paths: the modules of app/ and core/ (sub-packages
    included), the migrations and their template, every file of the dashboard (as app/static/...)."""
    files = {p.relative_to(ROOT).as_posix() for pkg in ("app", "core") for p in (ROOT / pkg).rglob("*.py")
             if "__pycache__" not in p.parts}
    files.add("app/migrations/script.py.mako")
    files |= {"app/static/" + p.relative_to(ROOT / "static").as_posix()
              for p in (ROOT / "static").rglob("*") if p.is_file()}
    return files


def test_wheel_installs_outside_the_checkout_and_serves(tmp_path):
    times = {}
    src = tmp_path / "src"
    src.mkdir()
    for name in SOURCES:
        if (ROOT / name).is_dir():
            shutil.copytree(ROOT / name, src / name, ignore=shutil.ignore_patterns("__pycache__", "*.pyc"))
        else:
            shutil.copy(ROOT / name, src / name)
    env = {k: v for k, v in os.environ.items() if k not in ("PYTHONPATH", "PYTHONHOME", "VIRTUAL_ENV")}

    t = time.monotonic()
    _run([sys.executable, "-m", "pip", "wheel", "--no-deps", "--quiet", "-w", tmp_path / "dist", src], env=env)
    times["wheel_build"] = round(time.monotonic() - t, 1)
    (wheel,) = (tmp_path / "dist").glob("axleload-*.whl")
    with zipfile.ZipFile(wheel) as zf:
        names = set(zf.namelist())
    missing = sorted(_expected_files() - names)
    assert not missing, f"not in the wheel: {missing}"
    assert not [n for n in names if n.startswith(("static/", "tests/"))], "the wheel has top-level static/ or tests/"

    venv = tmp_path / "venv"
    t = time.monotonic()
    _run([sys.executable, "-m", "venv", venv], env=env)
    # (--no-compile: quicker; the modules the service imports are compiled when it first imports them)
    _run([venv / "bin" / "python", "-m", "pip", "install", "--quiet", "--no-compile", wheel], env=env, cwd=tmp_path)
    times["install"] = round(time.monotonic() - t, 1)

    run_dir = tmp_path / "run"  # nothing of the checkout on sys.path: not the cwd, not PYTHONPATH
    run_dir.mkdir()
    where = _run([venv / "bin" / "python", "-c",
                  "import app, core, app.main as m, app.store as s; print(app.__file__, core.__file__, "
                  "m.STATIC_DIR, s.MIGRATIONS)"], env=env, cwd=run_dir).stdout.split()
    site = str(venv / "lib")
    assert all(p.startswith(site) for p in where), f"imported from outside the fresh environment: {where}"

    data = tmp_path / "data"
    data.mkdir()
    t = time.monotonic()
    done = subprocess.run([venv / "bin" / "python", HERE / "smoke.py", "first", "--data", data,
                           "--record", tmp_path / "record.json"], env=env, cwd=run_dir, capture_output=True,
                          text=True, timeout=900)
    times["serve_checks"] = round(time.monotonic() - t, 1)
    assert done.returncode == 0, (done.stdout + done.stderr)[-6000:]
    record = json.loads((tmp_path / "record.json").read_text())
    assert record["modules"] >= 2 and record["plotly_bytes"] > 1_000_000
    REPORT.parent.mkdir(parents=True, exist_ok=True)
    REPORT.write_text(json.dumps({"seconds": times, "wheel_bytes": wheel.stat().st_size, **record}, indent=2) + "\n")
