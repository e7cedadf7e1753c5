"""Server settings, from the environment with the FLEXARM_ prefix (e.g. FLEXARM_PORT=9000)."""

from __future__ import annotations

from pydantic import Field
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
    max_running_jobs: int = Field(2, ge=1, description="batch jobs running at once")
    max_stored_jobs: int = Field(32, ge=1, description="batch jobs kept (running or finished)")
    job_ttl: float = Field(900.0, gt=0, description="how long finished job results are kept [s]")
    stream_chunk: int = Field(100, ge=10, le=10_000, description="samples per websocket chunk")
    max_streams: int = Field(256, ge=1, description="websocket streams open at once")
    ws_send_timeout: float = Field(10.0, gt=0, description="a client that does not read is dropped [s]")
    ws_max_message: int = Field(1 << 20, ge=1024, description="largest websocket frame [bytes]")
    viser_port: int = Field(0, ge=0, le=65535, description="loopback port of viser (0: any free)")
    cors_origins: list[str] = Field(default_factory=list, description="CORS origins (none by default)")
    simulate_workers: int = Field(8, ge=1, le=64, description="threads running simulations")
