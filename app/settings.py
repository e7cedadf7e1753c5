"""Server settings, from the environment with the FLEXARM_ prefix (e.g. FLEXARM_PORT=9000)."""

from __future__ import annotations

import os
from pathlib import Path

from pydantic import Field, SecretStr
from pydantic_settings import BaseSettings, SettingsConfigDict


class Settings(BaseSettings):
    """Where to listen and the limits that keep one user from starving the others."""

    model_config = SettingsConfigDict(env_prefix="FLEXARM_", extra="ignore")

    host: str = Field("127.0.0.1", description="bind address (0.0.0.0 to serve a LAN)")
    port: int = Field(8000, ge=0, le=65535)
    max_duration: float = Field(60.0, gt=0, le=600, description="longest simulated time [s]")
    max_samples: int = Field(200_001, ge=2, le=1_000_001, description="most samples in one run")
    max_body_bytes: int = Field(1 << 20, ge=1024, description="largest request body [bytes]")
    max_sweep_runs: int = Field(10_000, ge=1, description="most runs in one batch job")
    max_map_samples: int = Field(20_000_000, ge=1, description="most samples in one pole map")
    max_running_maps: int = Field(2, ge=1, description="pole maps computed at once")
    max_running_jobs: int = Field(2, ge=1, description="batch chunks computing at once (worker "
                                  "threads; jobs of different clients take turns on them)")
    max_stored_jobs: int = Field(1024, ge=1, description="batch jobs kept (queued, running or "
                                 "finished), all clients")
    job_ttl: float = Field(900.0, gt=0, description="how long finished job results are kept [s]")
    stream_chunk: int = Field(100, ge=10, le=10_000, description="samples per websocket chunk")
    max_streams: int = Field(256, ge=1, description="websocket streams open at once")
    ws_send_timeout: float = Field(10.0, gt=0, description="a client that does not read is dropped [s]")
    ws_max_message: int = Field(1 << 20, ge=1024, description="largest websocket frame [bytes]")
    # permessage-deflate runs on the event loop: 3-5 ms of it per 3-s run (200 KB of JSON). A
    # class of 30 dragging sliders on 2 cores (benchmarks/load_class.py) then completes 31 of 9000
    # runs (p95 500 ms) instead of thousands (p95 ~100 ms); it also re-compressed viser's zstd
    # frames through the /viser/ bridge for nothing. Off by default: 2.6x more bytes on the LAN
    # (~50 MB/s for that class), far less CPU. Turn it on for a slow network.
    ws_deflate: bool = Field(False, description="compress websocket frames (permessage-deflate)")
    viser_port: int = Field(0, ge=0, le=65535, description="loopback port of viser (0: any free)")
    cors_origins: list[str] = Field(default_factory=list, description="CORS origins (none by default)")
    simulate_workers: int = Field(8, ge=1, le=64, description="threads running simulations")
    sim_processes: int = Field(0, ge=0, le=256,
                               description="worker processes for streams and REST (0: one per core)")
    dask_scheduler: str | None = Field(
        None, pattern=r"^(tcp|tls)://[^\s/]+:[0-9]{1,5}$",
        description="run batch jobs on this Dask distributed scheduler (tcp://host:port); "
                    "unset: in the server process")
    dask_chunk: int = Field(2048, ge=1, le=1_000_000, description="runs per Dask task of a batch job")
    # --- lab-network hardening (issue 15): who may talk to us, and how much one client may hold
    allowed_hosts: list[str] = Field(
        default_factory=list,
        description="Host names (besides loopback, IP literals, this machine's names and --host) "
                    "the server answers to; '*.example.edu' matches subdomains (DNS rebinding guard)")
    trusted_proxies: list[str] = Field(
        default_factory=list,
        description="addresses of reverse proxies whose client header is believed (none: every "
                    "client is its TCP address)")
    client_ip_header: str = Field("x-forwarded-for",
                                  description="header a trusted proxy puts the client address in")
    max_streams_per_client: int = Field(8, ge=1, description="streams one client may hold open")
    max_bridges_per_client: int = Field(8, ge=1, description="3D views one client may hold open")
    max_jobs_per_client: int = Field(2, ge=1, description="batch jobs one client may have queued or running")
    max_active_jobs: int = Field(64, ge=1, description="batch jobs queued or running, all clients")
    max_stored_jobs_per_client: int = Field(16, ge=1, description="jobs kept for one client")
    max_stored_runs: int = Field(500_000, ge=1, description="batch runs kept, all clients")
    max_requests_per_client: int = Field(
        16, ge=1, description="simulations one client may have running or waiting (429 beyond)")
    simulations_per_client: int = Field(
        2, ge=1, description="simulations of one client running at once (the rest wait their turn)")
    http_send_timeout: float = Field(30.0, gt=0,
                                     description="an HTTP client that stops reading is dropped [s]")
    max_answer_bytes: int = Field(
        256 << 20, ge=1 << 20,
        description="result arrays held by answers being sent, all clients (503 beyond) [bytes]")
    run_seconds: float = Field(
        5.0, gt=0, le=600,
        description="wall time one simulation may take before it stops as aborted [s]")
    run_work_base: float = Field(
        2e4, gt=0, description="plant work (friction events, sub-steps) a run may spend at once")
    # stick-slip at rest with noisy gauges costs ~20-30 units per sample (WorkBudget's docstring):
    # at 10 the unknown_payload preset's adaptive run was cut off at ~5 s (its fixed twin at ~7 s
    # when run for 60 s); issue 15's ~1,500 per sample is still stopped within a few dozen samples
    run_work_per_sample: float = Field(
        60.0, gt=0, description="plant work a run may spend per sample on average")
    shutdown_grace: float = Field(5.0, gt=0, le=60,
                                  description="how long open connections get to finish on SIGTERM [s]")

    # lab sessions (exercises, hand-ins, the instructor's view: README "Running a graded lab")
    data_dir: Path = Field(default_factory=lambda: _default_data_dir(),
                           description="where the default SQLite database lives (a volume in Docker)")
    database_url: str | None = Field(None, description="SQLAlchemy URL (sqlite:///..., "
                                     "postgresql://user@host/db); default: SQLite in data_dir")
    exercises_dir: Path | None = Field(None, description="instructor's exercise TOML files "
                                       "(added to the built-in set; same id replaces a built-in)")
    instructor_token: SecretStr | None = Field(None, min_length=8, description="enables /instructor "
                                               "and the class list (Authorization: Bearer <token>)")
    submission_rate: int = Field(12, ge=1, description="hand-ins per client per submission_window")
    submission_window: float = Field(60.0, gt=0, description="rate-limit window of hand-ins [s]")
    max_submissions: int = Field(100_000, ge=1, description="hand-ins stored at most (all exercises)")

    def db_url(self) -> str:
        """The database URL: FLEXARM_DATABASE_URL, or an SQLite file in the data directory."""
        if self.database_url:
            return self.database_url
        return f"sqlite:///{(self.data_dir / 'flexarm.sqlite3').resolve()}"


def _default_data_dir() -> Path:
    base = os.environ.get("XDG_DATA_HOME") or str(Path.home() / ".local" / "share")
    return Path(base) / "flexarm"
