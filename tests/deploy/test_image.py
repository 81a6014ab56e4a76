"""The Docker image, built from this checkout and checked as its user would run it, on a machine with
no container registry: a base image made from Debian packages stands in for python:3.11-slim
(``base-image.sh``, kept between runs), the project's Dockerfile is built on it by podman, and the
checks run in build steps FROM the image (``Containerfile.check``, ``smoke.py``), because here podman
can build but not run a container.

Sizes and times go to ``out/deploy/image.json``.
"""
from __future__ import annotations

import hashlib
import json
import os
import shutil
import subprocess
import sys
import time
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[2]
HERE = Path(__file__).resolve().parent
#: Where the base image's root file system is kept (a tarball named after the recipe's hash).
CACHE = Path(os.environ.get("AXLELOAD_DEPLOY_CACHE", ROOT / ".cache" / "deploy"))
REPORT = ROOT / "out" / "deploy" / "image.json"
#: This run's tags (two runs at once on one machine must not check each other's image); the image
#: built last is kept as :latest, so that its layers stay in podman's cache for the next build.
RUN_ID = f"run-{os.getpid()}-{int(time.time())}"
IMAGE = f"localhost/axleload-test:{RUN_ID}"
LATEST = "localhost/axleload-test:latest"
CHECK = f"localhost/axleload-check:{RUN_ID}"
#: The issue's goal for the image (bytes, as `podman image inspect` counts them).
MAX_IMAGE_BYTES = 700_000_000
#: The host's CA bundle, mounted into the build for pip where the network needs it.
CA_BUNDLES = [os.environ.get(k) for k in ("PIP_CERT", "SSL_CERT_FILE", "REQUESTS_CA_BUNDLE")] + [
    "/etc/ssl/certs/ca-certificates.crt"]
BUILD = ["build", "--isolation", "chroot", "--format", "docker"]  # docker format: keeps the HEALTHCHECK

_report: dict = {}


def _cannot_build() -> str | None:
    """Why this machine cannot build images at all, or None."""
    if not sys.platform.startswith("linux"):
        return "image builds need Linux"
    if os.geteuid() != 0:
        return "image builds here need root (podman build --isolation chroot, debootstrap)"
    missing = [tool for tool in ("podman", "debootstrap") if shutil.which(tool) is None]
    if missing:
        return (f"{' and '.join(missing)} not installed (`make test` installs podman, debootstrap and runc "
                "with apt-get when run as root)")
    return None


pytestmark = pytest.mark.skipif(_cannot_build() is not None, reason=_cannot_build() or "")


def _run(cmd: list, timeout: float = 1800, **kw) -> subprocess.CompletedProcess:
    """Run a command; on failure, fail the test with the end of its output."""
    done = subprocess.run([str(c) for c in cmd], capture_output=True, text=True, timeout=timeout, **kw)
    if done.returncode != 0:
        out = (done.stdout + done.stderr)[-6000:]
        pytest.fail(f"{' '.join(map(str, cmd[:4]))} ... exited with {done.returncode}:\n{out}", pytrace=False)
    return done


def _write_report(**entries) -> None:
    _report.update(entries)
    REPORT.parent.mkdir(parents=True, exist_ok=True)
    REPORT.write_text(json.dumps(_report, indent=2) + "\n")


@pytest.fixture(scope="module")
def base_image() -> str:
    """The Debian stand-in for python:3.11-slim, built once per version of its recipe."""
    digest = hashlib.sha256((HERE / "base-image.sh").read_bytes()).hexdigest()[:12]
    tag = f"localhost/axleload-base:{digest}"
    t = time.monotonic()
    if subprocess.run(["podman", "image", "exists", tag]).returncode == 0:
        how = "present"
    else:
        tarball = CACHE / f"base-{digest}.tar"
        how = "imported" if tarball.is_file() else "debootstrap"
        _run(["sh", HERE / "base-image.sh", tag, tarball])
        for stale in set(CACHE.glob("base-*.tar")) - {tarball}:  # an earlier recipe's
            stale.unlink()
    _write_report(base_image=tag, base_how=how, base_seconds=round(time.monotonic() - t, 1),
                  base_bytes=_inspect(tag)["Size"])
    return tag


def _inspect(tag: str) -> dict:
    return json.loads(_run(["podman", "image", "inspect", tag]).stdout)[0]


def _mounts(tmp: Path) -> list[str]:
    """Build options that hand the host's CA bundle to pip in every build step: a folder mounted as
    /etc/xdg/pip (a folder pip reads its site configuration from) with a pip.conf naming the bundle.
    (A file mounted on its own under /etc/ssl/certs made podman 4.3 drop a later mount at /data.)"""
    bundle = next((Path(p) for p in CA_BUNDLES if p and Path(p).is_file()), None)
    if bundle is None:
        return []
    conf = tmp / "pip-conf"
    conf.mkdir(exist_ok=True)
    shutil.copy(bundle, conf / "ca.pem")
    (conf / "pip.conf").write_text("[global]\ncert = /etc/xdg/pip/ca.pem\n")
    return ["-v", f"{conf}:/etc/xdg/pip:ro"]


@pytest.fixture(scope="module")
def image(base_image, tmp_path_factory):
    """The project's Dockerfile built on the base image (its dependencies' layer kept between runs)."""
    tmp = tmp_path_factory.mktemp("image")
    t = time.monotonic()
    _run(["podman", *BUILD, "--build-arg", f"BASE_IMAGE={base_image}", *_mounts(tmp), "-t", IMAGE,
          "-f", ROOT / "Dockerfile", ROOT])
    info = _inspect(IMAGE)
    _write_report(image=IMAGE, image_seconds=round(time.monotonic() - t, 1), image_bytes=info["Size"],
                  own_layers_bytes=info["Size"] - _report["base_bytes"])
    yield info
    previous = subprocess.run(["podman", "image", "inspect", "--format", "{{.Id}}", LATEST],
                              capture_output=True, text=True).stdout.strip()
    subprocess.run(["podman", "tag", IMAGE, LATEST], capture_output=True)
    subprocess.run(["podman", "untag", IMAGE, IMAGE], capture_output=True)
    if previous and previous != info["Id"]:
        subprocess.run(["podman", "rmi", previous], capture_output=True)  # untagged now: its own layers go


def _image_user(tag: str, name: str) -> tuple[int, int]:
    """(uid of the user ``name`` in the image's /etc/passwd, owner uid of its /data)."""
    root = Path(_run(["podman", "image", "mount", tag]).stdout.strip())
    try:
        uid = next(int(line.split(":")[2]) for line in (root / "etc" / "passwd").read_text().splitlines()
                   if line.split(":")[0] == name)
        return uid, (root / "data").stat().st_uid
    finally:
        subprocess.run(["podman", "image", "unmount", tag], capture_output=True)


def test_image_config(image):
    """What `docker run` reads from the image: a non-root user, the data volume, the port, the
    HEALTHCHECK (kept by the Docker format), the command; and its size."""
    config = image["Config"]
    assert config["User"] == "axleload"
    assert "/data" in config["Volumes"] and "8000/tcp" in config["ExposedPorts"]
    assert "AXLELOAD_DATA_DIR=/data" in config["Env"]
    assert config["Cmd"] == ["axleload", "serve", "--host", "0.0.0.0", "--port", "8000"]
    assert "docker" in image["ManifestType"]  # the OCI format has no HEALTHCHECK
    health = image.get("Healthcheck") or config.get("Healthcheck")
    assert health and "/api/health" in " ".join(health["Test"]), f"no HEALTHCHECK in {image}"
    uid, data_owner = _image_user(IMAGE, "axleload")
    assert uid != 0 and data_owner == uid  # a new volume on /data starts owned by the service's user
    assert image["Size"] <= MAX_IMAGE_BYTES, f"image {image['Size'] / 1e6:.0f} MB > {MAX_IMAGE_BYTES / 1e6:.0f} MB"


def test_image_serves_and_keeps_its_data(image, tmp_path):
    """In a build step FROM the image, as its user: the service starts, answers /api/health, serves the
    dashboard and Plotly, runs the baseline preset to successful and its HEALTHCHECK passes, on a volume
    at /data; a second image built on the first, on the same volume (a second container), still has
    the job and its result."""
    context = tmp_path / "check"
    context.mkdir()
    for name in ("Containerfile.check", "smoke.py"):
        shutil.copy(HERE / name, context / name)
    test = (image.get("Healthcheck") or image["Config"].get("Healthcheck") or {}).get("Test", [])
    assert test[:1] == ["CMD-SHELL"], f"HEALTHCHECK {test}"
    (context / "healthcheck.sh").write_text(test[1] + "\n")
    volume = tmp_path / "volume"  # as `-v axleload-data:/data`: a new volume takes /data's owner
    volume.mkdir()
    uid, _ = _image_user(IMAGE, "axleload")
    os.chown(volume, uid, uid)
    mounts = [*_mounts(tmp_path), "-v", f"{volume}:/data"]
    try:
        times = {}
        # --layers=false: the checks run anew every time, and leave no intermediate image behind.
        for phase, parent in (("first", IMAGE), ("again", f"{CHECK}-first")):
            t = time.monotonic()
            done = _run(["podman", *BUILD, "--layers=false", "--build-arg", f"IMAGE={parent}", "--build-arg",
                         f"PHASE={phase}", *mounts, "-t", f"{CHECK}-{phase}", "-f", context / "Containerfile.check",
                         context])
            times[phase] = round(time.monotonic() - t, 1)
            assert f"{phase}: every check passed" in done.stdout + done.stderr
        record = json.loads((volume / "smoke-record.json").read_text())
        _write_report(check_seconds=times, check_record=record)
        assert record["modules"] >= 2 and record["plotly_bytes"] > 1_000_000
    finally:
        for phase in ("again", "first"):
            subprocess.run(["podman", "rmi", f"{CHECK}-{phase}"], capture_output=True)
