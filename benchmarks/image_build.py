"""How long the service's image takes to build from a cached base (issue 18's target: at most 4 minutes).

Two builds of the project's Dockerfile with podman on the Debian stand-in base that
``tests/deploy/test_image.py`` keeps (``localhost/axleload-base:<hash of base-image.sh>``; run that test
once first, or ``sh tests/deploy/base-image.sh TAG TARBALL``):

* **nothing cached but the base** (``--no-cache``): every layer anew, the dependencies downloaded
  from the package index and installed, the wheel built, the kernels compiled;
* **a code change** (the dependencies' layer cached): the sources copied to a temporary context with
  one line added to ``core/__init__.py``, so the wheel and its install run again, as after a commit.

    python benchmarks/image_build.py          # both builds; writes the JSON and the docs section

Results go to ``benchmarks/image_build_results.json`` and a section of ``docs/benchmarks.md``. The
build needs root and podman (``make test`` installs them); the network only to the package index.
"""
from __future__ import annotations

import hashlib
import json
import os
import shutil
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from benchmarks._doc import write_section

OUT = ROOT / "benchmarks" / "image_build_results.json"
BEGIN, END = "<!-- image_build: written by benchmarks/image_build.py -->", "<!-- /image_build -->"
TAG = "localhost/axleload-bench:build"
BUILD = ["podman", "build", "--isolation", "chroot", "--format", "docker"]
GOAL_S = 240.0
#: What the build's context needs (the Dockerfile copies these and nothing else).
CONTEXT = ("pyproject.toml", "setup.py", "README.md", "Dockerfile", "core", "app", "static")


def base_tag() -> str:
    digest = hashlib.sha256((ROOT / "tests" / "deploy" / "base-image.sh").read_bytes()).hexdigest()[:12]
    return f"localhost/axleload-base:{digest}"


def pip_mount(tmp: Path) -> list[str]:
    """The host's CA bundle for pip inside the build (as the image test hands it), when there is one."""
    for name in (os.environ.get("PIP_CERT"), os.environ.get("SSL_CERT_FILE"), "/etc/ssl/certs/ca-certificates.crt"):
        if name and Path(name).is_file():
            conf = tmp / "pip-conf"
            conf.mkdir(exist_ok=True)
            shutil.copy(name, conf / "ca.pem")
            (conf / "pip.conf").write_text("[global]\ncert = /etc/xdg/pip/ca.pem\n")
            return ["-v", f"{conf}:/etc/xdg/pip:ro"]
    return []


def context_copy(tmp: Path, changed: bool) -> Path:
    ctx = tmp / ("changed" if changed else "as-is")
    ctx.mkdir()
    for name in CONTEXT:
        src = ROOT / name
        if src.is_dir():
            shutil.copytree(src, ctx / name, ignore=shutil.ignore_patterns("__pycache__", "*.pyc", "*.so"))
        else:
            shutil.copy2(src, ctx / name)
    if changed:
        with open(ctx / "core" / "__init__.py", "a", encoding="utf-8") as fh:
            fh.write(f"# image build benchmark {time.time()}\n")
    return ctx


def timed_build(ctx: Path, extra: list[str], mounts: list[str]) -> float:
    started = time.monotonic()
    done = subprocess.run([*BUILD, *extra, "--build-arg", f"BASE_IMAGE={base_tag()}", *mounts, "-t", TAG,
                           "-f", str(ctx / "Dockerfile"), str(ctx)], check=False, capture_output=True, text=True)
    if done.returncode != 0:
        sys.exit(f"podman build failed ({done.returncode}):\n{(done.stdout + done.stderr)[-4000:]}")
    return round(time.monotonic() - started, 1)


def run() -> dict:
    if subprocess.run(["podman", "image", "exists", base_tag()], check=False).returncode != 0:
        sys.exit(f"no base image {base_tag()}: run tests/deploy/test_image.py once first")
    load_before = os.getloadavg()[0]
    with tempfile.TemporaryDirectory(prefix="axleload-image-") as name:
        tmp = Path(name)
        mounts = pip_mount(tmp)
        cold = timed_build(context_copy(tmp, changed=False), ["--no-cache"], mounts)
        warm = timed_build(context_copy(tmp, changed=True), [], mounts)
    size = json.loads(subprocess.run(["podman", "image", "inspect", TAG], check=False, capture_output=True,
                                     text=True).stdout)[0]["Size"]
    subprocess.run(["podman", "rmi", TAG], check=False, capture_output=True)
    return {"no_cache_s": cold, "code_change_s": warm, "goal_s": GOAL_S, "image_bytes": size,
            "base": base_tag(), "machine": {"cpus": os.cpu_count(), "load_average_before": round(load_before, 2),
                                            "load_average_after": round(os.getloadavg()[0], 2)},
            "date": time.strftime("%Y-%m-%d %H:%M UTC", time.gmtime()),
            "command": "python benchmarks/image_build.py"}


def section(res: dict) -> list[str]:
    m = res["machine"]
    verdict = "met" if res["no_cache_s"] <= res["goal_s"] else "NOT met"
    return [
        BEGIN,
        "## Building the image (issue 18)",
        "",
        (f"`{res['command']}` ({res['date']}; {m['cpus']} CPUs shared with other users, load average"
         f" {m['load_average_before']:.1f} before, {m['load_average_after']:.1f} after): the Dockerfile built by"
         f" podman (`--isolation chroot --format docker`) on the cached Debian stand-in base `{res['base']}`."),
        "",
        "| Build | Wall (s) | Goal |",
        "|---|---|---|",
        (f"| nothing cached but the base (`--no-cache`: dependencies downloaded and installed) |"
         f" {res['no_cache_s']:.1f} | ≤ {res['goal_s']:.0f} s ({verdict}) |"),
        f"| after a code change (the dependencies' layer cached) | {res['code_change_s']:.1f} | |",
        "",
        (f"Image size {res['image_bytes'] / 1e6:.0f} MB. The download from the package index is part of the"
         " first row, so its time depends on the network as well as on the machine."),
        END,
    ]


def main() -> None:
    if sys.argv[1:] == ["--doc"]:
        res = json.loads(OUT.read_text())
    else:
        res = run()
        OUT.write_text(json.dumps(res, indent=1) + "\n")
    print(json.dumps(res, indent=1))
    write_section(BEGIN, END, section(res))


if __name__ == "__main__":
    main()
