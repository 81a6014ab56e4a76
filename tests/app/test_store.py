"""The job store: transitions and start-up recovery with several services on one database."""
from app.store import JobStore


def test_start_up_fails_only_jobs_whose_service_is_gone(tmp_path):
    url = f"sqlite:///{tmp_path / 'jobs.db'}"
    live, gone = JobStore(url), JobStore(url)
    mine = live.create("simulate", {"n": 1})
    assert live.mark_running(mine.id)
    orphan = gone.create("simulate", {"n": 2})
    gone.dispose()  # its service stopped: its job can never finish
    newcomer = JobStore(url)
    try:
        assert newcomer.interrupt_unfinished() == [orphan.id]
        assert newcomer.get(orphan.id).status == "failed"
        assert newcomer.get(mine.id).status == "running"  # another live service's job is left alone
    finally:
        live.dispose()
        newcomer.dispose()


def test_transitions_only_move_forward(tmp_path):
    store = JobStore(f"sqlite:///{tmp_path / 'jobs.db'}")
    try:
        job = store.create("simulate", {})
        assert store.finish(job.id, "dismissed", "dismissed by the user")
        assert not store.mark_running(job.id)  # a dismissed job never starts
        assert not store.set_progress(job.id, 50.0)  # and a worker learns it was dismissed
        assert not store.finish(job.id, "successful", "done")
        assert store.get(job.id).status == "dismissed"
        items, total = store.list(limit=10)
        assert total == 1 and items[0].id == job.id
    finally:
        store.dispose()
