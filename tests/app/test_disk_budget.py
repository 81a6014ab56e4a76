"""The data directory's disk budget (AXLELOAD_MAX_DATA_BYTES): estimates, eviction, 507s, health.

On real files: a temporary data directory with a small budget, and (where this process may mount
one) a 32 MB tmpfs filled to its last byte.
"""
from __future__ import annotations

import copy
import os
import subprocess
import time
from pathlib import Path

import pytest
from fastapi.testclient import TestClient

from app import budget
from app.budget import Limits
from app.disk import FREE_MARGIN_BYTES, tree_bytes
from app.main import create_app
from app.schemas import CaseSchema
from app.settings import Settings

from .conftest import BASE_URL


def _job_bytes(data_dir: Path, job_id: str) -> int:
    return tree_bytes(data_dir / "jobs" / job_id)


@pytest.mark.parametrize("variant", ["baseline", "fine_step", "no_identification"])
def test_the_output_estimate_bounds_what_a_job_writes(api, small_case, wait_job, tmp_path, variant):
    case = small_case()
    if variant == "fine_step":
        case["solver"]["time_step"] = 0.0005
    if variant == "no_identification":
        case["identification"] = None
    with api() as client:
        job = client.post("/api/jobs", json=case).json()["id"]
        assert wait_job(client, job)["status"] == "successful"
        written = _job_bytes(tmp_path, job)
    estimate = budget.case_output_bytes(CaseSchema.model_validate(case), Limits.of(Settings()))
    assert written > 100_000  # (a real result was measured)
    assert written <= estimate <= 4 * written, (written, estimate)


def test_the_oldest_finished_jobs_are_evicted_to_make_room(api, small_case, wait_job, tmp_path):
    estimate = budget.case_output_bytes(CaseSchema.model_validate(small_case()), Limits.of(Settings()))
    with api(max_data_bytes=3 * estimate) as client:
        done = []
        for _ in range(8):
            resp = client.post("/api/jobs", json=small_case())
            assert resp.status_code == 201, resp.text
            done.append(resp.json()["id"])
            assert wait_job(client, done[-1])["status"] == "successful"
            disk = client.get("/api/health").json()["disk"]
            assert disk["budget_bytes"] == 3 * estimate and disk["free_bytes"] > 0
        # The newest jobs are kept, the oldest went to make room; the directory stays within its budget.
        assert client.get(f"/api/jobs/{done[-1]}").status_code == 200
        assert client.get(f"/api/jobs/{done[0]}").status_code == 404
        assert not (tmp_path / "jobs" / done[0]).exists()
        assert tree_bytes(tmp_path) <= 3 * estimate
        kept = [j for j in done if client.get(f"/api/jobs/{j}").status_code == 200]
        assert kept == done[-len(kept):] and 2 <= len(kept) < len(done), kept


def test_a_job_over_the_whole_budget_and_a_budget_held_by_queued_jobs_are_507s(api, small_case, long_case,
                                                                              wait_job, tmp_path):
    big = small_case()
    big["solver"]["time_step"] = 0.0001  # ~22 000 steps: ~12 MB estimated
    slow = long_case(small_case())
    with api(max_data_bytes=4_000_000, max_workers=1) as client:
        over = client.post("/api/jobs", json=big)
        assert over.status_code == 507, over.text
        assert "AXLELOAD_MAX_DATA_BYTES" in over.json()["detail"] and "whole budget" in over.json()["detail"]
        assert client.get("/api/jobs").json()["total"] == 0
    estimate = budget.case_output_bytes(CaseSchema.model_validate(slow), Limits.of(Settings()))
    with api(max_data_bytes=int(2.5 * estimate), max_workers=1) as client:
        first = client.post("/api/jobs", json=slow).json()["id"]
        second = client.post("/api/jobs", json=slow)
        assert second.status_code == 201, second.text
        # Both jobs hold their estimates and nothing has finished: nothing can be evicted.
        third = client.post("/api/jobs", json=slow)
        assert third.status_code == 507, third.text
        detail = third.json()["detail"]
        assert "AXLELOAD_MAX_DATA_BYTES" in detail and "estimated" in detail and "DELETE /api/jobs" in detail
        assert client.get("/api/jobs").json()["total"] == 2
        # DELETE (a dismissal of the unfinished jobs, then their deletion) gives the room back at once.
        assert client.delete(f"/api/jobs/{second.json()['id']}").status_code == 200
        assert client.get("/api/health").json()["disk"]["held_bytes"] == estimate
        assert client.post("/api/jobs", json=slow).status_code == 201  # its room taken again
        for job in [j["id"] for j in client.get("/api/jobs").json()["items"]]:
            if client.delete(f"/api/jobs/{job}").status_code == 200:  # dismissed (it had not finished)
                assert client.delete(f"/api/jobs/{job}").status_code == 204  # deleted
        assert client.get("/api/health").json()["disk"]["held_bytes"] == 0
        again = client.post("/api/jobs", json=slow)
        assert again.status_code == 201, again.text
        client.delete(f"/api/jobs/{again.json()['id']}")


def _mount_tmpfs(path: Path, size_mb: int) -> bool:
    path.mkdir()
    if os.geteuid() != 0:
        return False
    done = subprocess.run(["mount", "-t", "tmpfs", "-o", f"size={size_mb}m", "tmpfs", str(path)],
                          check=False, capture_output=True)
    return done.returncode == 0


def _fill(path: Path, leave: int) -> Path:
    """A ballast file filling ``path``'s file system to ``leave`` free bytes (0: to ENOSPC)."""
    ballast = path / "ballast.bin"
    block = b"\0" * 65536
    try:
        with open(ballast, "ab", buffering=0) as f:
            while os.statvfs(path).f_bavail * os.statvfs(path).f_frsize > leave + len(block):
                f.write(block)
            while leave == 0:
                f.write(b"\0" * 4096)
    except OSError:  # (the file system is full: what was asked)
        pass
    return ballast


def test_a_real_full_tmpfs_data_directory(small_case, wait_job, tmp_path):
    mnt = tmp_path / "tmpfs"
    if not _mount_tmpfs(mnt, 32):
        pytest.skip("cannot mount a tmpfs here (needs root)")
    try:
        app = create_app(Settings(data_dir=mnt, executor="inline"))
        with TestClient(app, base_url=BASE_URL) as client:
            done = client.post("/api/jobs", json=small_case()).json()["id"]
            assert wait_job(client, done)["status"] == "successful"
            health = client.get("/api/health").json()["disk"]
            assert health["budget_bytes"] is None and 0 < health["free_bytes"] < 32 * 2**20 - 1_000_000
            # Less free than a job's estimate plus the margin: the finished job is evicted first, then refused.
            ballast = _fill(mnt, FREE_MARGIN_BYTES)
            time.sleep(0.6)
            refused = client.post("/api/jobs", json=small_case())
            assert refused.status_code == 507, refused.text
            assert "file system" in refused.json()["detail"] and "free" in refused.json()["detail"]
            assert client.get(f"/api/jobs/{done}").status_code == 404  # evicted trying to make room
            ballast.unlink()
            done = client.post("/api/jobs", json=small_case()).json()["id"]
            assert wait_job(client, done)["status"] == "successful"
            # Filled to the last byte: DELETE still frees the job's space (its files go before its record).
            ballast = _fill(mnt, 0)
            assert os.statvfs(mnt).f_bavail < 16
            first = client.delete(f"/api/jobs/{done}")
            print(f"DELETE on the full tmpfs: {first.status_code}")
            assert first.status_code in (204, 507), first.text
            assert not (mnt / "jobs" / done).exists()
            assert os.statvfs(mnt).f_bavail * os.statvfs(mnt).f_frsize > 1_000_000
            if first.status_code == 507:
                assert client.delete(f"/api/jobs/{done}").status_code == 204
            assert client.get(f"/api/jobs/{done}").status_code == 404
            ballast.unlink()
    finally:
        subprocess.run(["umount", "-l", str(mnt)], check=False, capture_output=True)


def test_deep_copy_of_cases_is_not_shared(small_case):
    # (guard for the fixtures above: each factory call is a fresh case)
    a, b = small_case(), small_case()
    a["solver"]["time_step"] = 1.0
    assert b["solver"]["time_step"] != 1.0 and copy.deepcopy(a) == a
