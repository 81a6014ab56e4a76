"""The job store: job records in SQL (SQLite with WAL by default, PostgreSQL by URL).

Result arrays live on disk under ``<data_dir>/jobs/<id>/`` and are written atomically; the
database keeps each job's status, progress, timestamps, error text and its parameters (compact
JSON, so a job can be rerun; listings do not read them).

The schema is managed by Alembic (``app/migrations``): opening a store upgrades its database to the
newest revision, a database made before migrations existed included. A job's ``kind`` is plain
text: a new kind of job needs no migration.
"""
from __future__ import annotations

import json
import os
import socket
import time
import uuid
from dataclasses import dataclass
from datetime import datetime, timezone
from typing import Any

from pathlib import Path

import sqlalchemy as sa

STATUSES = ("accepted", "running", "successful", "failed", "dismissed")
FINISHED = ("successful", "failed", "dismissed")

_metadata = sa.MetaData()
jobs = sa.Table(
    "jobs", _metadata,
    sa.Column("id", sa.String(36), primary_key=True),
    sa.Column("kind", sa.String(40), nullable=False),
    sa.Column("status", sa.String(16), nullable=False, index=True),
    sa.Column("progress", sa.Float, nullable=False, default=0.0),
    sa.Column("message", sa.Text, nullable=False, default=""),
    sa.Column("error", sa.Text, nullable=True),
    sa.Column("params", sa.Text, nullable=False),
    sa.Column("summary", sa.Text, nullable=True),
    sa.Column("created_at", sa.DateTime(timezone=True), nullable=False, index=True),
    sa.Column("started_at", sa.DateTime(timezone=True), nullable=True),
    sa.Column("finished_at", sa.DateTime(timezone=True), nullable=True, index=True),
    sa.Column("owner", sa.String(300), nullable=True),  # "host:pid:store" of the service that runs it
    sa.Column("warnings", sa.Text, nullable=True),  # JSON list: said before the run (its layout), kept to its end
)

_LIVE_STORES: set[str] = set()  # stores open in this process
#: How often a live service renews the lease on its unfinished jobs (s), and how long a lease lasts:
#: a job of another host whose lease ran out belongs to a service that is gone (a replaced container
#: has another host name; its process cannot be asked).
HEARTBEAT_S, LEASE_S = 30.0, 180.0
#: What a job interrupted by a shutdown of its service says (message), and what a restart says.
SHUTDOWN_MESSAGE = "interrupted by a shutdown of the service"
RESTART_MESSAGE = "interrupted by a restart of the service"


def _alive(owner: str | None, now: float | None = None) -> bool:
    """Whether the service that owns a job still runs.

    ``owner`` is ``host:pid:store[:lease]``: on this host the process is asked; on another, its lease
    (the epoch second it last renewed, :data:`HEARTBEAT_S`) must be younger than :data:`LEASE_S`.
    An owner of another host written without a lease (an older release) is taken as alive.
    """
    try:
        host, pid, token, *lease = owner.split(":")
        pid = int(pid)
        lease = float(lease[0]) if lease else None
    except (AttributeError, ValueError, IndexError):
        return False
    if host != socket.gethostname():
        if lease is None:
            return True  # not ours to judge
        return (time.time() if now is None else now) - lease < LEASE_S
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
    params: dict | None  # None in listings (not read)
    summary: dict | None
    created_at: datetime
    started_at: datetime | None
    finished_at: datetime | None
    warnings: tuple[str, ...] = ()  # (checked before the run, e.g. its sensor layout; kept while it runs and after)

    @property
    def finished(self) -> bool:
        return self.status in FINISHED


def _record(row) -> JobRecord:
    m = row._mapping
    aware = lambda d: d if d is None or d.tzinfo else d.replace(tzinfo=timezone.utc)  # noqa: E731 (SQLite drops tz)
    params = m.get("params")
    return JobRecord(id=m["id"], kind=m["kind"], status=m["status"], progress=float(m["progress"]),
                     message=m["message"] or "", error=m["error"],
                     params=None if params is None else json.loads(params),
                     summary=None if m["summary"] is None else json.loads(m["summary"]),
                     created_at=aware(m["created_at"]), started_at=aware(m["started_at"]),
                     finished_at=aware(m["finished_at"]),
                     warnings=tuple(json.loads(m["warnings"])) if m.get("warnings") else ())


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


MIGRATIONS = Path(__file__).resolve().parent / "migrations"
#: The revision a database made before migrations existed is at (same tables and indexes).
FIRST_REVISION = "0001"


def _alembic_config(connection):
    from alembic.config import Config

    cfg = Config()
    cfg.set_main_option("script_location", str(MIGRATIONS))
    cfg.attributes["connection"] = connection
    return cfg


def upgrade(engine: sa.Engine) -> str:
    """Bring a database's schema to the newest revision; returns that revision."""
    from alembic import command
    from alembic.runtime.migration import MigrationContext

    with engine.begin() as conn:
        inspector = sa.inspect(conn)
        if inspector.has_table("jobs") and not inspector.has_table("alembic_version"):
            command.stamp(_alembic_config(conn), FIRST_REVISION)  # made by an older release
        command.upgrade(_alembic_config(conn), "head")
    with engine.connect() as conn:
        return MigrationContext.configure(conn).get_current_revision()


_LIST_COLUMNS = [c for c in jobs.c if c.name != "params"]


class JobStore:
    """Create, read and update job records. Safe to use from several threads and processes."""

    def __init__(self, url: str):
        self.url = url
        self.engine = make_engine(url)
        self.revision = upgrade(self.engine)
        self.token = uuid.uuid4().hex[:12]
        self.owner_prefix = f"{socket.gethostname()}:{os.getpid()}:{self.token}"
        _LIVE_STORES.add(self.token)

    @property
    def owner(self) -> str:
        """This store's owner text with a fresh lease (``host:pid:store:epoch``)."""
        return f"{self.owner_prefix}:{int(time.time())}"

    def _own(self):
        return jobs.c.owner.startswith(self.owner_prefix + ":")

    def heartbeat(self) -> int:
        """Renew the lease on this store's unfinished jobs (other hosts judge them by it); returns how many."""
        with self.engine.begin() as conn:
            return conn.execute(jobs.update().where(self._own()).where(jobs.c.status.in_(("accepted", "running")))
                                .values(owner=self.owner)).rowcount

    def interrupt_own(self, message: str, error: str) -> list[str]:
        """Fail this store's unfinished jobs with ``message`` and ``error`` (its service shuts down)."""
        with self.engine.begin() as conn:
            ids = list(conn.execute(sa.select(jobs.c.id).where(self._own()).where(
                jobs.c.status.in_(("accepted", "running")))).scalars())
            if ids:
                conn.execute(jobs.update().where(jobs.c.id.in_(ids)).where(jobs.c.status.in_(("accepted", "running")))
                             .values(status="failed", message=message, error=error, finished_at=_now()))
        return ids

    def interrupted_jobs(self) -> list[str]:
        """Ids of the jobs failed by a shutdown or a restart of their service, not yet requeued, oldest first."""
        with self.engine.connect() as conn:
            return list(conn.execute(sa.select(jobs.c.id).where(jobs.c.status == "failed").where(
                jobs.c.message.in_((SHUTDOWN_MESSAGE, RESTART_MESSAGE))).order_by(jobs.c.created_at)).scalars())

    def claim_requeue(self, job_id: str, new_message: str) -> bool:
        """Mark an interrupted job as requeued (``new_message``); False if another service claimed it first."""
        with self.engine.begin() as conn:
            return conn.execute(jobs.update().where(jobs.c.id == job_id).where(jobs.c.status == "failed").where(
                jobs.c.message.in_((SHUTDOWN_MESSAGE, RESTART_MESSAGE))).values(message=new_message)).rowcount > 0

    def dispose(self) -> None:
        _LIVE_STORES.discard(self.token)
        self.engine.dispose()

    def create(self, kind: str, params: dict | str, message: str = "accepted") -> JobRecord:
        """A new ``accepted`` job; ``params`` as a dict or as JSON text already encoded."""
        job_id = uuid.uuid4().hex
        text = params if isinstance(params, str) else json.dumps(params, separators=(",", ":"))
        with self.engine.begin() as conn:
            conn.execute(jobs.insert().values(id=job_id, kind=kind, status="accepted", progress=0.0,
                                              message=message, params=text, created_at=_now(),
                                              owner=self.owner))
        return self.get(job_id, params=True)

    def count(self, status: str) -> int:
        """How many jobs have ``status`` (indexed)."""
        with self.engine.connect() as conn:
            return int(conn.execute(sa.select(sa.func.count()).select_from(jobs).where(jobs.c.status == status))
                       .scalar_one())

    def get(self, job_id: str, params: bool = False) -> JobRecord | None:
        """A job; its parameters (which can be large) only if asked for."""
        query = jobs.select() if params else sa.select(*_LIST_COLUMNS)
        with self.engine.connect() as conn:
            row = conn.execute(query.where(jobs.c.id == job_id)).first()
        return None if row is None else _record(row)

    def list(self, offset: int = 0, limit: int = 50, status: str | None = None) -> tuple[list[JobRecord], int]:
        query = sa.select(*_LIST_COLUMNS)  # parameters can be large: a listing does not read them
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
        for name in ("summary", "warnings"):
            if values.get(name) is not None:
                values[name] = json.dumps(values[name] if name == "summary" else list(values[name]))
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

    def finished_before(self, moment: datetime) -> list[str]:
        """Ids of the jobs that finished before ``moment`` (retention)."""
        with self.engine.connect() as conn:
            return list(conn.execute(sa.select(jobs.c.id).where(jobs.c.finished_at < moment)).scalars())

    def oldest_finished(self, limit: int) -> list[str]:
        """Ids of up to ``limit`` finished jobs, the oldest to finish first (the disk budget's eviction)."""
        with self.engine.connect() as conn:
            return list(conn.execute(sa.select(jobs.c.id).where(jobs.c.status.in_(FINISHED)).order_by(
                jobs.c.finished_at, jobs.c.id).limit(limit)).scalars())

    def unfinished_among(self, ids: list[str], statuses: tuple[str, ...] = ("accepted", "running")) -> set[str]:
        """Which of ``ids`` are jobs with one of ``statuses`` (default: not finished)."""
        found: set[str] = set()
        with self.engine.connect() as conn:
            for start in range(0, len(ids), 500):
                found.update(conn.execute(sa.select(jobs.c.id).where(jobs.c.id.in_(ids[start:start + 500])).where(
                    jobs.c.status.in_(statuses))).scalars())
        return found

    def existing(self, ids: list[str]) -> set[str]:
        """Which of ``ids`` are jobs."""
        found: set[str] = set()
        with self.engine.connect() as conn:
            for start in range(0, len(ids), 500):
                chunk = ids[start:start + 500]
                found.update(conn.execute(sa.select(jobs.c.id).where(jobs.c.id.in_(chunk))).scalars())
        return found

    def checkpoint(self) -> None:
        """SQLite: fold the write-ahead log back into the database and truncate it (it never shrinks
        by itself while the service runs)."""
        if self.engine.dialect.name != "sqlite":
            return
        try:
            with self.engine.connect() as conn:
                conn.exec_driver_sql("PRAGMA wal_checkpoint(TRUNCATE)")
        except sa.exc.OperationalError:  # busy: the next upkeep round tries again
            pass

    def others_unfinished(self) -> bool:
        """Whether another live service has unfinished jobs in this store."""
        with self.engine.connect() as conn:
            owners = set(conn.execute(sa.select(jobs.c.owner).where(jobs.c.status.in_(("accepted", "running"))))
                         .scalars())
        return any(not (o or "").startswith(self.owner_prefix + ":") and _alive(o) for o in owners)

    def interrupt_unfinished(self) -> list[str]:
        """Jobs whose service process has died cannot finish; mark them failed (at start-up, and by the
        service's upkeep: a service on another host that is gone is known by its lease running out).

        Jobs of other live service processes sharing this database are left alone. Returns the ids
        of the jobs marked.
        """
        with self.engine.connect() as conn:
            rows = conn.execute(sa.select(jobs.c.id, jobs.c.owner).where(
                jobs.c.status.in_(("accepted", "running")))).all()
        dead = [r.id for r in rows if not (r.owner or "").startswith(self.owner_prefix + ":") and not _alive(r.owner)]
        if not dead:
            return []
        with self.engine.begin() as conn:
            marked = conn.execute(
                jobs.update().where(jobs.c.id.in_(dead)).where(jobs.c.status.in_(("accepted", "running"))).values(
                    status="failed", message=RESTART_MESSAGE,
                    error="the service restarted before this job finished; resubmit it", finished_at=_now())
                .returning(jobs.c.id)).scalars().all()
        return list(marked)
