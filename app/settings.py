"""Application settings: one object, read from ``AXLELOAD_*`` environment variables, validated at start-up."""
from __future__ import annotations

from functools import cached_property
from pathlib import Path
from typing import Literal

from pydantic import Field, SecretStr, model_validator
from pydantic_settings import BaseSettings, SettingsConfigDict


class Settings(BaseSettings):
    """Where data lives, how jobs run, and the limits that protect the service.

    Every field can be set by an environment variable of the same name with the ``AXLELOAD_``
    prefix, e.g. ``AXLELOAD_DATA_DIR=/data``.
    """

    model_config = SettingsConfigDict(env_prefix="AXLELOAD_", extra="ignore")

    data_dir: Path = Field(Path("data"), description="Job results, the SQLite database and the modes cache")
    database_url: str | None = Field(
        None, description="SQLAlchemy URL of the job store; default SQLite in data_dir (PostgreSQL: "
                          "postgresql+psycopg://user:pass@host/db)")
    executor: Literal["inline", "process", "dask"] = Field(
        "process", description="'process': a local pool of spawned worker processes; 'inline': threads in this "
                               "process (tests); 'dask': a Dask distributed scheduler (dask_address)")
    max_workers: int = Field(2, ge=1, le=256, description="Worker processes (or threads) for jobs")
    dask_address: str | None = Field(None, description="Dask scheduler address, e.g. tcp://10.0.0.5:8786; "
                                                       "setting it selects the 'dask' executor")
    max_sweep_cases: int = Field(1000, ge=1, le=100_000, description="Largest sweep grid accepted")
    max_table2_runs: int = Field(
        100, ge=1, description="Most runs (presets × seeds) of a Table 2 job in the field setting, each about 13 s "
                               "of one worker: 100 runs ≈ 22 min (15 presets × 5 seeds, the default, fit; 15 × 20 "
                               "≈ 65 min is refused, 422 at seeds)")
    max_time_steps: int = Field(
        200_000, ge=1000, description="Largest simulation accepted (time steps); the solver keeps mode shapes "
                                      "under every wheel at every half step: ~0.8 GB at this limit with 6 wheels "
                                      "and 20 modes")
    max_solver_work: int = Field(
        60_000_000, ge=1000, description="Largest time steps × modes × wheel contacts of one simulation (the "
                                         "solver keeps 32 bytes per unit: ~1.9 GB at this limit)")
    max_result_values: int = Field(
        10_000_000, ge=1000, description="Largest result (time steps × (1 + 3 per station + 3 per axle) values; "
                                         "about 20 bytes each as JSON)")
    max_plate_dof_modes: int = Field(
        2_000_000, ge=1000, description="Largest plate eigen-solve: FE degrees of freedom × modes (a few seconds "
                                        "at this limit)")
    max_grid_values: int = Field(1_000_000, ge=100, description="Largest plot grid of /api/bridges: points × modes")
    max_params_bytes: int = Field(2_000_000, ge=1000, description="Largest job parameters (compact JSON) stored")
    max_body_bytes: int = Field(8_000_000, ge=1000, description="Largest JSON request body (413 beyond)")
    max_upload_bytes: int = Field(50_000_000, ge=1000, description="Largest measurements upload")
    max_modes_values: int = Field(
        12_500_000, ge=1000, description="Most numbers an uploaded modes file may hold (array elements, about 8 "
                                         "bytes each once read: 100 MB at this limit), costed from the NPZ's array "
                                         "headers or the JSON/CSV text before it is read")
    max_modes_file_bytes: int = Field(200_000_000, ge=1000, description="Largest modes file shipped to a Dask worker")
    max_queued_jobs: int = Field(1000, ge=1, description="Most jobs waiting for a worker (status accepted) at once; a "
                                                       "submission beyond is a 429 with Retry-After")
    max_queued_per_client: int = Field(
        200, ge=1, description="Most jobs one client (its address) may have waiting for a worker at once; a "
                               "submission beyond is a 429 with Retry-After naming this limit")
    max_data_bytes: int | None = Field(
        None, ge=1_000_000, description="Disk budget of the data directory (bytes: job files, uploads, modes cache, "
                                        "job store). Each submission's output is estimated from its request; when "
                                        "it does not fit, the oldest finished jobs are deleted, and if that is not "
                                        "enough it is refused (507). Unset: only the file system's free space")
    gzip_max_bytes: int = Field(
        8_000_000, ge=0, description="Largest response gzipped per request (bytes); larger downloads (views files, "
                                     "results, a large result as CSV) are sent uncompressed")
    web_threads: int = Field(6, ge=2, le=64, description="Threads of the web process that run requests (synchronous "
                                                        "routes, file downloads); more requests wait for one")
    submission_slots: int = Field(1, ge=1, le=64, description="Submissions (JSON POST, PUT, PATCH) validated and costed "
                                                             "at once; more wait, holding no thread")
    page_size_limit: int = Field(200, ge=1, le=10_000, description="Largest page of GET /api/jobs")
    modal_timeout_s: float = Field(120.0, gt=0, description="Longest /api/bridges request, waiting for the plot "
                                                             "worker included (s; 503 beyond)")
    plot_time_s: float = Field(20.0, gt=0, description="Time budget of one /api/bridges plot on the plot worker (s): "
                                                       "beyond, it is stopped (503) and the next user's plot starts")
    retention_days: float | None = Field(
        None, gt=0, description="Finished jobs (records, results, uploads) older than this are deleted, and "
                                "calibrated model files neither saved nor named by a job for this long; unset: kept "
                                "until deleted")
    modes_cache_bytes: int = Field(2_000_000_000, ge=0, description="Size cap of the on-disk modes cache; the "
                                                                    "least recently used entries go first")
    maintenance_interval_s: float = Field(600.0, gt=0, description="How often retention and the cache cap are "
                                                                   "applied (s)")
    requeue_interrupted: bool = Field(
        False, description="At start-up, submit again (as new jobs with the same parameters) the jobs a shutdown or a "
                           "restart of the service interrupted; unset: they stay failed, saying why")
    api_token: SecretStr | None = Field(
        None, description="If set, every jobs/sweeps/identify/bridges request needs 'Authorization: Bearer <token>'")
    allowed_hosts: str = Field(
        "localhost,127.0.0.1,::1", description="Comma-separated host names the service answers to (Host header; "
                                               "DNS rebinding); '*' for any")

    @model_validator(mode="after")
    def _choose_executor(self):
        if self.dask_address and self.executor != "dask":
            object.__setattr__(self, "executor", "dask")
        if self.executor == "dask" and not self.dask_address:
            raise ValueError("executor 'dask' needs AXLELOAD_DASK_ADDRESS")
        return self

    @property
    def allowed_host_list(self) -> list[str]:
        return [h.strip().lower().strip("[]") for h in self.allowed_hosts.split(",") if h.strip()]

    @cached_property
    def resolved_database_url(self) -> str:
        return self.database_url or f"sqlite:///{(self.data_dir / 'axleload.db').resolve()}"

    @property
    def jobs_dir(self) -> Path:
        return self.data_dir / "jobs"

    @property
    def cache_dir(self) -> Path:
        return self.data_dir / "cache" / "modes"

    def prepare(self) -> None:
        """Create the data directories (fails fast on an unwritable data dir)."""
        self.jobs_dir.mkdir(parents=True, exist_ok=True)
        self.cache_dir.mkdir(parents=True, exist_ok=True)
