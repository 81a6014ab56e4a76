"""The paper's Table 2 reproduced as one job: ``POST /api/reproductions/table2`` (the dashboard's paper
view), job kind ``table2``. The result is ``result.json``: in the ``"paper"`` setting (default)
:func:`core.table2.table2`'s rows, in the ``"field"`` setting (realistic setting 2, as ``axleload
reproduce table2 --setting field``) :func:`core.table2.table2_field`'s, whose document says
``"setting": "field"``."""
from __future__ import annotations

import json

from ..tasks import Throttle, hand_over, started
from .base import JobKind, register


@register
class Table2(JobKind):
    name = "table2"

    def submit(self, seeds: list[int], setting: str = "paper", presets: list[str] | None = None):
        # The paper setting's parameters stay {"seeds": [...]}, as jobs stored before the setting existed.
        params = {"seeds": list(seeds)}
        if setting != "paper":
            params["setting"] = setting
        if presets is not None:
            params["presets"] = list(presets)
        job = self.create(params, params)
        self.launch(job, run_table2_task, list(seeds), self.service.out_dir(job.id), setting,
                    None if presets is None else list(presets))
        return job

    def rerun(self, job):
        return self.submit(job.params["seeds"], job.params.get("setting", "paper"), job.params.get("presets"))

    def submitted(self, params: dict) -> dict:
        return params


def run_table2_task(seeds: list[int], out_dir: str | None, setting: str = "paper", presets: list[str] | None = None,
                    progress=None) -> dict:
    """The paper's Table 2 reproduced (:func:`core.table2.table2`, or :func:`core.table2.table2_field` in the
    ``"field"`` setting, only the ``presets`` given if any); ``result.json`` is the result."""
    from core import table2

    started(progress)
    if setting == "field":
        result = table2.table2_field(seeds=seeds, names=presets, progress=Throttle(progress))
    else:
        result = table2.table2(seeds=seeds, progress=Throttle(progress))
    files = {"result.json": json.dumps(result, allow_nan=False).encode()}
    summary = {"rows": len(result["rows"]), "seeds": list(seeds), "runtime_s": result["runtime_s"]}
    if setting != "paper":
        summary["setting"] = setting
    return hand_over(summary, files, out_dir)
