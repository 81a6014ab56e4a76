"""The paper's Table 2 reproduced as one job: ``POST /api/reproductions/table2`` (the dashboard's paper
view), job kind ``table2``. The result is ``result.json`` (:func:`core.table2.table2`'s rows)."""
from __future__ import annotations

import json

from ..tasks import Throttle, hand_over, started
from .base import JobKind, register


@register
class Table2(JobKind):
    name = "table2"

    def submit(self, seeds: list[int]):
        job = self.create({"seeds": list(seeds)}, {"seeds": list(seeds)})
        self.launch(job, run_table2_task, list(seeds), self.service.out_dir(job.id))
        return job

    def rerun(self, job):
        return self.submit(job.params["seeds"])

    def submitted(self, params: dict) -> dict:
        return params


def run_table2_task(seeds: list[int], out_dir: str | None, progress=None) -> dict:
    """The paper's Table 2 reproduced (:func:`core.table2.table2`); ``result.json`` is the result."""
    from core import table2

    started(progress)
    result = table2.table2(seeds=seeds, progress=Throttle(progress))
    files = {"result.json": json.dumps(result, allow_nan=False).encode()}
    return hand_over({"rows": len(result["rows"]), "seeds": list(seeds), "runtime_s": result["runtime_s"]},
                     files, out_dir)
