"""The job store: job records in SQL (SQLite with WAL by default, PostgreSQL by URL).

Result arrays live on disk under ``<data_dir>/jobs/<id>/`` and are written atomically by the
workers; the database keeps each job's status, progress, timestamps, error text and its
parameters (so a job can be rerun).
"""
from __future__ import annotations

import json
import os
import socket
import uuid
from dataclasses import dataclass
from datetime import datetime, timezone
from typing import Any

import sqlalchemy as sa

STATUSES = ("accepted", "running", "successful", "failed", "dismissed")
FINISHED = ("successful", "failed", "dismissed")

_metadata = sa.MetaData()
jobs = sa.Table(
    "jobs", _metadata,
    sa.Column("id", sa.String(36), primary_key=True),
    sa.Column("kind", sa.String(16), nullable=False),
    sa.Column("status", sa.String(16), nullable=False, index=True),
    sa.Column("progress", sa.Float, nullable=False, default=0.0),
    sa.Column("message", sa.Text, nullable=False, default=""),
    sa.Column("error", sa.Text, nullable=True),
    sa.Column("params", sa.Text, nullable=False),
    sa.Column("summary", sa.Text, nullable=True),
    sa.Column("created_at", sa.DateTime(timezone=True), nullable=False, index=True),
    sa.Column("started_at", sa.DateTime(timezone=True), nullable=True),
    sa.Column("finished_at", sa.DateTime(timezone=True), nullable=True),
    sa.Column("owner", sa.String(300), nullable=True),  # "host:pid:store" of the service that runs it
)

_LIVE_STORES: set[str] = set()  # stores open in this process


def _alive(owner: str | None) -> bool:
    """Whether the service that owns a job still runs (knowable on this host only)."""
    try:
        host, pid, token = owner.rsplit(":", 2)
        pid = int(pid)
    except (AttributeError, ValueError):
        return False
    if host != socket.gethostname():
        return True  # another machine's service: not ours to judge
    if pid == os.getpid():
        return token in _LIVE_STORES
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    except PermissionError:
        return True  # exists, owned by another user
    return True


def _now() -> datetime:
    return datetime.now(timezone.utc)


@dataclass(frozen=True)
class JobRecord:
    id: str
    kind: str
    status: str
    progress: float
    message: str
    error: str | None
    params: dict
    summary: dict | None
    created_at: datetime
    started_at: datetime | None
    finished_at: datetime | None

    @property
    def finished(self) -> bool:
        return self.status in FINISHED


def _record(row) -> JobRecord:
    m = row._mapping
    aware = lambda d: d if d is None or d.tzinfo else d.replace(tzinfo=timezone.utc)  # noqa: E731 (SQLite drops tz)
    return JobRecord(id=m["id"], kind=m["kind"], status=m["status"], progress=float(m["progress"]),
                     message=m["message"] or "", error=m["error"], params=json.loads(m["params"]),
                     summary=None if m["summary"] is None else json.loads(m["summary"]),
                     created_at=aware(m["created_at"]), started_at=aware(m["started_at"]),
                     finished_at=aware(m["finished_at"]))


def make_engine(url: str) -> sa.Engine:
    """An engine; SQLite gets WAL journaling (concurrent readers with one writer, across processes)."""
    if url.startswith("sqlite"):
        engine = sa.create_engine(url, connect_args={"check_same_thread": False, "timeout": 30})

        @sa.event.listens_for(engine, "connect")
        def _pragmas(dbapi_conn, _record):
            cur = dbapi_conn.cursor()
            cur.execute("PRAGMA journal_mode=WAL")
            cur.execute("PRAGMA synchronous=NORMAL")
            cur.close()

        return engine
    return sa.create_engine(url, pool_pre_ping=True)


class JobStore:
    """Create, read and update job records. Safe to use from several threads and processes."""

    def __init__(self, url: str):
        self.url = url
        self.engine = make_engine(url)
        _metadata.create_all(self.engine)
        self.owner = f"{socket.gethostname()}:{os.getpid()}:{uuid.uuid4().hex[:12]}"
        _LIVE_STORES.add(self.owner.rsplit(":", 1)[1])

    def dispose(self) -> None:
        _LIVE_STORES.discard(self.owner.rsplit(":", 1)[1])
        self.engine.dispose()

    def create(self, kind: str, params: dict, message: str = "accepted") -> JobRecord:
        job_id = uuid.uuid4().hex
        with self.engine.begin() as conn:
            conn.execute(jobs.insert().values(id=job_id, kind=kind, status="accepted", progress=0.0,
                                              message=message, params=json.dumps(params), created_at=_now(),
                                              owner=self.owner))
        return self.get(job_id)

    def get(self, job_id: str) -> JobRecord | None:
        with self.engine.connect() as conn:
            row = conn.execute(jobs.select().where(jobs.c.id == job_id)).first()
        return None if row is None else _record(row)

    def list(self, offset: int = 0, limit: int = 50, status: str | None = None) -> tuple[list[JobRecord], int]:
        query = jobs.select()
        count = sa.select(sa.func.count()).select_from(jobs)
        if status is not None:
            query = query.where(jobs.c.status == status)
            count = count.where(jobs.c.status == status)
        query = query.order_by(jobs.c.created_at.desc(), jobs.c.id).offset(offset).limit(limit)
        with self.engine.connect() as conn:
            rows = conn.execute(query).all()
            total = conn.execute(count).scalar_one()
        return [_record(r) for r in rows], int(total)

    def update(self, job_id: str, *, only_if_status: tuple[str, ...] | None = None, **values: Any) -> bool:
        """Update fields; with ``only_if_status`` the update applies only from those states.

        Returns whether a row changed (so a dismissed job is never flipped back to running).
        """
        if "summary" in values and values["summary"] is not None:
            values["summary"] = json.dumps(values["summary"])
        stmt = jobs.update().where(jobs.c.id == job_id)
        if only_if_status is not None:
            stmt = stmt.where(jobs.c.status.in_(only_if_status))
        with self.engine.begin() as conn:
            return conn.execute(stmt.values(**values)).rowcount > 0

    def mark_running(self, job_id: str) -> bool:
        return self.update(job_id, only_if_status=("accepted",), status="running", started_at=_now(),
                           message="running")

    def set_progress(self, job_id: str, percent: float, message: str | None = None) -> bool:
        values = {"progress": max(0.0, min(100.0, float(percent)))}
        if message is not None:
            values["message"] = message
        return self.update(job_id, only_if_status=("accepted", "running"), **values)

    def finish(self, job_id: str, status: str, message: str, error: str | None = None,
               summary: dict | None = None) -> bool:
        values = dict(status=status, message=message, error=error, finished_at=_now(), summary=summary)
        if status == "successful":
            values["progress"] = 100.0
        return self.update(job_id, only_if_status=("accepted", "running"), **values)

    def status(self, job_id: str) -> str | None:
        with self.engine.connect() as conn:
            return conn.execute(sa.select(jobs.c.status).where(jobs.c.id == job_id)).scalar_one_or_none()

    def delete(self, job_id: str) -> None:
        with self.engine.begin() as conn:
            conn.execute(jobs.delete().where(jobs.c.id == job_id))

    def interrupt_unfinished(self) -> int:
        """At start-up: jobs whose service process has died cannot finish; mark them failed.

        Jobs of other live service processes sharing this database are left alone.
        """
        with self.engine.connect() as conn:
            rows = conn.execute(sa.select(jobs.c.id, jobs.c.owner).where(
                jobs.c.status.in_(("accepted", "running")))).all()
        dead = [r.id for r in rows if r.owner != self.owner and not _alive(r.owner)]
        if not dead:
            return 0
        with self.engine.begin() as conn:
            return conn.execute(
                jobs.update().where(jobs.c.id.in_(dead)).where(jobs.c.status.in_(("accepted", "running"))).values(
                    status="failed", message="interrupted by a restart of the service",
                    error="the service restarted before this job finished; resubmit it", finished_at=_now())
            ).rowcount
