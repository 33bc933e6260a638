"""A real uvicorn server of an ASGI app, in a thread of the test process (random loopback port)."""

from __future__ import annotations

import contextlib
import threading
import time

import uvicorn


@contextlib.contextmanager
def threaded_server(app, **config):
    """Yield (base URL, port) of uvicorn serving ``app`` on 127.0.0.1; ``config``: more
    ``uvicorn.Config`` arguments (``http=``, ``limit_concurrency=`` ...)."""
    settings = {"host": "127.0.0.1", "port": 0, "log_level": "warning", "lifespan": "off", **config}
    server = uvicorn.Server(uvicorn.Config(app, **settings))
    thread = threading.Thread(target=server.run, daemon=True)
    thread.start()
    deadline = time.monotonic() + 20
    while not server.started and time.monotonic() < deadline:
        time.sleep(0.02)
    port = server.servers[0].sockets[0].getsockname()[1]
    try:
        yield f"http://127.0.0.1:{port}", port
    finally:
        server.should_exit = True
        thread.join(timeout=10)


@contextlib.contextmanager
def threaded_live_server(tmp_path):
    """Yield (base URL, app): the whole application (``create_app``, no evaluation workers, its
    scenarios under ``tmp_path``) served by :func:`threaded_server`; its live workers closed after."""
    from app.server.main import create_app
    from app.settings import Settings

    app = create_app(Settings(store_dir=tmp_path / "scenarios", evaluate_workers=0))
    try:
        with threaded_server(app, limit_concurrency=1000) as (url, _):
            yield url, app
    finally:
        app.state.live.worker.close()


def hold_the_first_update(app, monkeypatch) -> tuple[threading.Event, threading.Event]:
    """Wrap the server's call of its update workers so that the first update's sizing computes
    only once the test sets ``release``: (started, release). The updates after it go through."""
    worker = app.state.live.worker
    real = worker.run_update
    release, started = threading.Event(), threading.Event()

    def held(key, part, scenario):
        if part == "sizing" and not started.is_set():
            started.set()
            release.wait(30)
        return real(key, part, scenario)

    monkeypatch.setattr(worker, "run_update", held)
    return started, release


def fairness_guard(app):
    """The application's :class:`app.http.fairness.KeyFairness` middleware instance (its stack built if need be)."""
    from app.http.fairness import KeyFairness

    if app.middleware_stack is None:
        app.middleware_stack = app.build_middleware_stack()
    layer = app.middleware_stack
    while layer is not None and not isinstance(layer, KeyFairness):
        layer = getattr(layer, "app", None)
    return layer
