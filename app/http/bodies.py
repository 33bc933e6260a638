"""``BoundedBodyRoute``: large JSON bodies are parsed and validated in a worker process, not
in the server's event loop.

FastAPI parses and validates a route's body in the event loop, before the handler runs (a
sync handler too). A body of 90,000 unknown keys took 2.5 s there, and an 8-axis study of
10,000 values each 8 s, while every other request of the server waited. With this route
class, a JSON body over INLINE_BODY_BYTES (a scenario is ~2 kB, a live update ~2.5 kB) is
sent as bytes to the application's evaluation pool (:class:`app.compute.workers.WorkerPool`, fair
across clients, within ``validation_cpu_budget_s``), which answers the validated model, or
at most MAX_ERRORS errors and their count. The model instance is handed to FastAPI in
place of the parsed JSON; pydantic passes an instance of the body's own class through
without validating it again, so the handler gets exactly what the worker validated.

Smaller bodies, bodies that are not sent as JSON (FastAPI's 415) and an application without
workers (``evaluate_workers = 0``) take FastAPI's usual road. The OpenAPI schema is FastAPI's
own: the route declares its body model as usual.
"""

from __future__ import annotations

import asyncio
import json

from fastapi.exceptions import RequestValidationError
from fastapi.routing import APIRoute
from pydantic import BaseModel, ValidationError

from app.http.errors import MAX_ERRORS, client_key, json_invalid_response, unreadable_json_message
from app.compute.pools import evaluate_pool

#: Bodies up to this size are parsed and validated in the event loop (bounded: a few ms).
INLINE_BODY_BYTES = 32 << 10


class CappedValidationError(RequestValidationError):
    """A RequestValidationError carrying at most MAX_ERRORS errors, and how many there were."""

    def __init__(self, errors: list, total: int) -> None:
        super().__init__(errors)
        self.total = total


class UnreadableBody(Exception):
    """The body is not JSON that Python can read (nesting, digits, encoding); the message says why."""


def validate_body(model: type[BaseModel], body: bytes):
    """Worker entry: ``("ok", instance)`` or ``("errors", first MAX_ERRORS errors, count)``
    or ``("unreadable", message)``, as FastAPI would have found them (json.loads, then the model)."""
    try:
        data = json.loads(body)
    except json.JSONDecodeError as exc:
        return "errors", [{"type": "json_invalid", "loc": ("body", exc.pos), "msg": "JSON decode error", "input": {},
                           "ctx": {"error": exc.msg}}], 1
    except (RecursionError, ValueError) as exc:
        return "unreadable", unreadable_json_message(exc) or f"JSON decode error: {exc}"
    try:
        return "ok", model.model_validate(data)
    except ValidationError as exc:
        errors = exc.errors(include_url=False, include_input=False)
        return "errors", [{**e, "loc": ("body", *e["loc"])} for e in errors[:MAX_ERRORS]], len(errors)


def _is_json(content_type: str | None) -> bool:
    media = (content_type or "").split(";", 1)[0].strip().lower()
    return media == "application/json" or (media.startswith("application/") and media.endswith("+json"))


class BoundedBodyRoute(APIRoute):
    """An APIRoute whose large JSON body is validated in the evaluation pool (module docstring)."""

    def get_route_handler(self):
        original = super().get_route_handler()
        field = self.body_field
        model = field.field_info.annotation if field is not None else None
        if not (isinstance(model, type) and issubclass(model, BaseModel)):
            return original

        async def handler(request):
            body = await request.body()
            pool = evaluate_pool(request.app) if len(body) > INLINE_BODY_BYTES else None
            if pool is not None and _is_json(request.headers.get("content-type")):
                budget = request.app.state.settings.validation_cpu_budget_s
                future = pool.submit(client_key(request), validate_body, model, body, budget_s=budget, label="validation")
                # Not cancelled if the client goes: what it submitted (a study) is still created.
                outcome = await asyncio.wrap_future(future)
                if outcome[0] == "unreadable":
                    return json_invalid_response(outcome[1])
                if outcome[0] == "errors":
                    raise CappedValidationError(outcome[1], outcome[2])
                request._json = outcome[1]  # FastAPI's request.json() answers it; pydantic keeps an instance as is
            return await original(request)

        return handler
