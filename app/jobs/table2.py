"""The paper's Table 2 reproduced as one job: ``POST /api/reproductions/table2`` (the dashboard's paper
view), job kind ``table2``. The result is ``result.json``: in the ``"paper"`` setting (default)
:func:`core.table2.table2`'s rows, in the ``"field"`` setting (realistic setting 2, as ``axleload
reproduce table2 --setting field``) :func:`core.table2.table2_field`'s, whose document says
``"setting": "field"``."""
from __future__ import annotations

import json

from ..errors import InputError
from ..tasks import Throttle, hand_over, started
from .base import JobKind, register

#: Seconds of one worker a field-setting Table 2 run (a preset and a seed) takes: about 13 (15 presets × 20 seeds
#: ≈ 65 min; measured 11.0 s for baseline with one seed, 16.3 s for noise-10 with two, on the shared machine).
FIELD_RUN_S = 13.0


@register
class Table2(JobKind):
    name = "table2"

    def submit(self, seeds: list[int], setting: str = "paper", presets: list[str] | None = None):
        if setting == "field":
            check_field_runs(len(seeds), presets, self.service.settings.max_table2_runs)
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


def check_field_runs(n_seeds: int, presets: list[str] | None, max_runs: int) -> None:
    """Refuse (a 422 at ``seeds``) a field-setting Table 2 of more than ``max_runs`` (presets × seeds) runs, each
    about :data:`FIELD_RUN_S` of one worker: its cost stated, so that a job of an hour is not queued unseen."""
    from core import presets as core_presets

    n_presets = len(presets) if presets is not None else len(list(core_presets.names()))
    runs = n_presets * n_seeds
    if runs > max_runs:
        raise InputError("seeds", f"{n_presets} presets × {n_seeds} seeds = {runs} runs, about "
                         f"{runs * FIELD_RUN_S / 60:.0f} min of one worker at {FIELD_RUN_S:g} s a run, over the limit "
                         f"of {max_runs} runs (AXLELOAD_MAX_TABLE2_RUNS); use fewer seeds or presets, or run "
                         "`axleload reproduce table2 --setting field`")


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
