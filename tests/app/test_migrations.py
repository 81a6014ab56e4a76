"""The job store's schema under Alembic: a store made by the previous release opens, upgraded, jobs kept.

(PostgreSQL runs the same migrations in test_postgres.py.)
"""
from __future__ import annotations

from datetime import datetime, timezone

import sqlalchemy as sa

from app.store import JobStore


def _previous_schema(url: str) -> None:
    """The ``jobs`` table exactly as the release before migrations created it (``metadata.create_all``)."""
    metadata = sa.MetaData()
    table = sa.Table(
        "jobs", metadata,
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
        sa.Column("owner", sa.String(300), nullable=True),
    )
    engine = sa.create_engine(url)
    metadata.create_all(engine)
    now = datetime(2026, 1, 2, 3, 4, 5, tzinfo=timezone.utc)
    with engine.begin() as conn:
        conn.execute(table.insert().values(id="a" * 32, kind="simulate", status="successful", progress=100.0,
                                           message="done", params='{"case": {"n": 1}}', summary='{"n_steps": 10}',
                                           created_at=now, finished_at=now))
        conn.execute(table.insert().values(id="b" * 32, kind="sweep", status="failed", progress=20.0,
                                           message="failed", error="why", params='{"sweep": {}, "n_cases": 2}',
                                           created_at=now, finished_at=now))
    engine.dispose()


def test_a_store_made_with_the_previous_schema_is_upgraded_and_keeps_its_jobs(tmp_path):
    url = f"sqlite:///{tmp_path / 'old.db'}"
    _previous_schema(url)
    store = JobStore(url)
    try:
        assert store.revision == "0003"
        done = store.get("a" * 32, params=True)
        assert done.status == "successful" and done.summary == {"n_steps": 10} and done.params == {"case": {"n": 1}}
        assert store.get("b" * 32).error == "why"
        items, total = store.list()
        assert total == 2
        # The new revision's room for job kinds: a 40-character kind is data, not a schema change.
        job = store.create("table2_reproduction_with_a_long_name", {"x": 1})
        assert store.get(job.id).kind == "table2_reproduction_with_a_long_name"
        indexes = {ix["name"] for ix in sa.inspect(store.engine).get_indexes("jobs")}
        assert {"ix_jobs_status", "ix_jobs_created_at", "ix_jobs_finished_at"} <= indexes
        # 0003: a job's warnings, kept through its run (an old job has none)
        assert done.warnings == () and store.get("b" * 32).warnings == ()
        store.update(job.id, warnings=["the bridge's modes: A2 moved to y = 0.5 m"])
        store.mark_running(job.id)
        assert store.get(job.id).warnings == ("the bridge's modes: A2 moved to y = 0.5 m",)
        assert store.list()[0][0].warnings == ("the bridge's modes: A2 moved to y = 0.5 m",)
    finally:
        store.dispose()
    again = JobStore(url)  # opening an up-to-date store changes nothing
    try:
        assert again.revision == "0003" and again.list()[1] == 3
    finally:
        again.dispose()


def test_a_new_store_starts_at_the_newest_revision(tmp_path):
    store = JobStore(f"sqlite:///{tmp_path / 'new.db'}")
    try:
        assert store.revision == "0003"
        with store.engine.connect() as conn:
            assert conn.execute(sa.text("SELECT version_num FROM alembic_version")).scalar_one() == "0003"
    finally:
        store.dispose()
