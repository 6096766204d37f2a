"""JSON as RFC 8259 has it: finite numbers only, for every body and WebSocket message.

Python's ``json`` reads ``NaN``, ``Infinity`` and ``-Infinity``, and turns ``1e400`` into
infinity; none of them is a number a request can mean, and once inside, they break the
error reply itself (Starlette renders JSON with ``allow_nan=False``, so a 422 quoting one
became a 500). ``non_finite`` finds the first such number and names where it was.
"""

from __future__ import annotations

import json
import math
from collections.abc import Callable, Coroutine, Iterable
from typing import Any

from fastapi import Request, Response
from fastapi.exceptions import RequestValidationError
from fastapi.routing import APIRoute


class NonFinite:
    """Stands in for a number that is not finite while a document is parsed."""

    def __init__(self, text: str) -> None:
        self.text = text


class ParseError(ValueError):
    """A JSON document with a non-finite number: ``path`` to it and its ``text``."""

    def __init__(self, path: tuple[str | int, ...], text: str) -> None:
        where = ".".join(str(p) for p in path) or "the document"
        super().__init__(f"{where}: {text} is not a finite number")
        self.path = path
        self.text = text


def _float(text: str) -> float | NonFinite:
    value = float(text)
    return value if math.isfinite(value) else NonFinite(text)


def loads(text: str | bytes) -> Any:
    """``json.loads``, but a non-finite number raises ``ParseError`` naming its path.

    Malformed JSON raises ``json.JSONDecodeError`` (a ``ValueError``) as usual.
    """
    found: list[NonFinite] = []

    def mark(token: str) -> NonFinite:
        found.append(NonFinite(token))
        return found[-1]

    def checked(token: str) -> float | NonFinite:
        value = _float(token)
        if isinstance(value, NonFinite):
            found.append(value)
        return value

    doc = json.loads(text, parse_constant=mark, parse_float=checked)
    if found:
        raise ParseError(_path_to(doc, found[0]) or (), found[0].text)
    return doc


def _path_to(node: Any, target: NonFinite) -> tuple[str | int, ...] | None:
    """The keys and indices from the document's root to ``target``."""
    if node is target:
        return ()
    items: Iterable[tuple[str | int, Any]]
    if isinstance(node, dict):
        items = node.items()
    elif isinstance(node, list):
        items = enumerate(node)
    else:
        return None
    for key, child in items:
        below = _path_to(child, target)
        if below is not None:
            return (key, *below)
    return None


def non_finite(text: str | bytes) -> ParseError | None:
    """The first non-finite number in a JSON document, or None (also for malformed JSON)."""
    try:
        loads(text)
    except ParseError as exc:
        return exc
    except (ValueError, RecursionError):
        return None  # not ours to report: the usual JSON error follows
    return None


class StrictJsonRoute(APIRoute):
    """FastAPI routes whose bodies are checked for non-finite numbers before anything else."""

    def get_route_handler(self) -> Callable[[Request], Coroutine[Any, Any, Response]]:
        handler = super().get_route_handler()

        async def strict(request: Request) -> Response:
            bad = non_finite(await request.body())
            if bad is not None:
                raise RequestValidationError([_finite_error(bad)])
            return await handler(request)

        return strict


def _finite_error(bad: ParseError) -> dict[str, Any]:
    """As pydantic reports a field that must be a finite number."""
    loc = ("body", *bad.path)
    return {"type": "finite_number", "loc": loc, "msg": str(bad), "input": bad.text}
