"""``create_api_app()``: the REST API alone (the dashboard server adds its pages to it)."""

from __future__ import annotations

import time
from contextlib import asynccontextmanager

from fastapi import FastAPI
from fastapi.middleware.cors import CORSMiddleware

import idsice_core
from app.settings import Settings

from .errors import install_error_handlers
from app.http.auth import AccessKeys, AuthGuard
from app.http.fairness import KeyFairness
from app.http.guard import CORS_HEADERS, CORS_METHODS, RequestGuard, allowed_hosts_for
from .models import error_responses
from .router import api_router


class ServerTimingMiddleware:
    """Adds ``Server-Timing: app;dur=<ms>`` (time to the response's start) to every HTTP answer."""

    def __init__(self, app) -> None:
        self.app = app

    async def __call__(self, scope, receive, send):
        if scope["type"] != "http":
            await self.app(scope, receive, send)
            return
        start = time.perf_counter()

        async def timed_send(message):
            if message["type"] == "http.response.start":
                ms = (time.perf_counter() - start) * 1e3
                message.setdefault("headers", [])
                message["headers"] = [*message["headers"], (b"server-timing", f"app;dur={ms:.2f}".encode())]
            await send(message)

        await self.app(scope, receive, timed_send)


@asynccontextmanager
async def _lifespan(app: FastAPI):
    """Stop the evaluation worker pool (started at its first use) at shutdown."""
    try:
        yield
    finally:
        pool = getattr(app.state, "evaluate_pool", None)
        if pool is not None:
            pool.close()
            app.state.evaluate_pool = None


def create_api_app(settings: Settings | None = None) -> FastAPI:
    """The FastAPI application with the API at ``/api/v1`` and OpenAPI docs at ``/docs``.

    Every request first passes :class:`~app.http.guard.RequestGuard` (Host, Origin, body size).
    """
    app = FastAPI(
        title="IDSICE",
        version=idsice_core.__version__,
        summary="Mission design for the In-Drag Sail with Individually Controllable Elements (Qu, Xu, Luo 2019)",
        docs_url="/docs",
        openapi_url="/openapi.json",
        lifespan=_lifespan,
        # What the request guard may answer to any route (app.http.guard).
        responses=error_responses({
            400: "a Host header this server does not answer to (loc header.host)",
            401: "no access key, or an unknown one, on a team server (loc header.authorization)",
            403: "a state-changing request from another origin (loc header.origin)",
            413: "a request body over the size limit (loc body)",
        }),
    )
    app.state.settings = settings if settings is not None else Settings()
    app.state.evaluate_pool = None
    install_error_handlers(app)
    app.include_router(api_router)
    app.add_middleware(ServerTimingMiddleware)
    settings = app.state.settings
    # Only the origins listed may read answers from another page; none by default.
    app.add_middleware(CORSMiddleware, allow_origins=list(settings.cors_origins), allow_methods=list(CORS_METHODS),
                       allow_headers=list(CORS_HEADERS), expose_headers=["server-timing"])
    keys = AccessKeys.load(settings.access_keys_file) if settings.access_keys_file is not None else None
    app.state.access_keys = keys
    app.add_middleware(KeyFairness)  # inside the key's guard: a team server's requests are held by their key
    app.add_middleware(AuthGuard, keys=keys)  # inside the request guard: a foreign Host or Origin is refused first
    app.add_middleware(RequestGuard, allowed_hosts=allowed_hosts_for(settings), cors_origins=list(settings.cors_origins),
                       max_body_bytes=settings.max_body_bytes)  # added last: the outermost layer
    return app
