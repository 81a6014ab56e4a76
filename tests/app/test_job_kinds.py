"""Kinds of job: one class each, registered by name; the service runs any registered kind."""
from __future__ import annotations

import json

import pytest

from app.jobs import JobKind, register, registered
from app.jobs import base
from app.tasks import hand_over, started


def test_every_kind_the_api_submits_is_registered():
    assert list(registered()) == ["simulate", "identify", "sweep", "calibrate", "study", "table2", "stream", "stream_study", "wim"]


def count_words_task(words: list[str], out_dir: str | None, progress=None) -> dict:
    """The work of the kind below: a result file and a summary, handed over as every kind's are."""
    started(progress)
    return hand_over({"n_words": len(words)}, {"result.json": json.dumps({"words": words}).encode()}, out_dir)


class CountWords(JobKind):
    name = "count_words"

    def submit(self, words: list[str]):
        job = self.create({"words": words}, {"words": words})
        self.launch(job, count_words_task, words, self.service.out_dir(job.id))
        return job

    def rerun(self, job):
        return self.submit(job.params["words"])

    def submitted(self, params: dict) -> dict:
        return params


@pytest.fixture
def count_words():
    register(CountWords)
    yield CountWords
    base._KINDS.pop(CountWords.name)


def test_a_new_kind_is_one_class_and_its_registration(api, wait_job, count_words):
    with api() as client:
        job = client.app.state.service.submit("count_words", ["axle", "load"])
        done = wait_job(client, job.id)
        assert done["status"] == "successful" and done["kind"] == "count_words"
        assert done["summary"] == {"n_words": 2}
        assert client.get(f"/api/jobs/{job.id}/result").json() == {"words": ["axle", "load"]}
        csv = client.get(f"/api/jobs/{job.id}/result", params={"format": "csv"})
        assert csv.status_code == 422 and "JSON only" in csv.json()["detail"][0]["msg"]
        assert client.get(f"/api/jobs/{job.id}/case").json() == {"words": ["axle", "load"]}
        again = client.post(f"/api/jobs/{job.id}/rerun")
        assert again.status_code == 201
        assert wait_job(client, again.json()["id"])["summary"] == {"n_words": 2}


def test_a_kind_name_is_registered_once(count_words):
    class Other(CountWords):
        pass

    with pytest.raises(ValueError, match="already registered"):
        register(Other)
    register(CountWords)  # (the same class again: no change)
