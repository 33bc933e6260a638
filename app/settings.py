"""Application settings: one ``Settings`` class, read from ``IDSICE_*`` environment variables.

``IDSICE_STORE_DIR`` sets the scenario store's directory (default: a per-user data directory,
e.g. ``~/.local/share/idsice/scenarios`` on Linux); ``IDSICE_HOST``, ``IDSICE_PORT`` and
``IDSICE_VIEWER_PORT`` set where ``idsice serve`` listens; ``IDSICE_EVALUATE_WORKERS`` the number of
worker processes for ``POST /evaluate`` (``idsice serve`` defaults it to one per core, at most 3).
Batch studies: ``IDSICE_STUDIES_DIR`` (default ``studies`` beside the scenario store),
``IDSICE_STUDY_WORKERS`` (worker processes; default one per CPU, 1 runs in the server process)
and ``IDSICE_DASK_ADDRESS`` (a Dask scheduler, ``tcp://HOST:PORT``, instead of local workers).
Request checks (:mod:`app.api.guard`): ``IDSICE_MAX_BODY_BYTES`` (default 1 MiB),
``IDSICE_CORS_ORIGINS`` and ``IDSICE_ALLOWED_HOSTS`` (JSON lists, e.g. ``'["http://lab:9000"]'``).
"""

from __future__ import annotations

from pathlib import Path

import platformdirs
from pydantic import Field
from pydantic_settings import BaseSettings, SettingsConfigDict


def default_store_dir() -> Path:
    """Per-user data directory of IDSICE's scenario store."""
    return platformdirs.user_data_path("idsice", appauthor=False) / "scenarios"


class Settings(BaseSettings):
    """Settings of the IDSICE server and CLI (environment prefix ``IDSICE_``)."""

    model_config = SettingsConfigDict(env_prefix="IDSICE_", extra="ignore", frozen=True)

    store_dir: Path = Field(default_factory=default_store_dir, description="directory of the scenario store")
    host: str = Field("127.0.0.1", description="address of the HTTP server")
    port: int = Field(8000, ge=0, le=65535, description="port of the HTTP server (dashboard + API)")
    viewer_port: int = Field(8080, ge=0, le=65535, description="port of the viser 3D viewer")
    evaluate_workers: int = Field(
        0, ge=0, le=16,
        description="worker processes that run the parts of POST /evaluate side by side; 0 = in the request's thread",
    )
    studies_dir: Path | None = Field(None, description="directory of batch-study jobs; None = 'studies' beside store_dir")
    study_workers: int | None = Field(None, ge=1, le=256, description="worker processes for batch studies; None = one per CPU")
    dask_address: str | None = Field(None, description="Dask scheduler for batch studies, tcp://HOST:PORT; None = local workers")
    max_body_bytes: int = Field(1 << 20, ge=1024, le=1 << 30, description="largest request body, bytes (413 beyond)")
    cors_origins: list[str] = Field(
        default_factory=list,
        description="other origins (scheme://host:port) whose pages may call the API; default none: same origin only",
    )
    allowed_hosts: list[str] | None = Field(
        None,
        description="Host header names answered; None = the loopback names when bound to loopback, else any",
    )
