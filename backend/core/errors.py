"""API errors and the handlers that turn every bad input into a 4xx naming the field (never a 500)."""

import logging
from typing import Any
from urllib.parse import parse_qsl, unquote

from fastapi import FastAPI, Request
from fastapi.exceptions import RequestValidationError
from fastapi.responses import JSONResponse
from pydantic import BaseModel
from sqlalchemy.exc import DataError, InterfaceError, OperationalError
from starlette.exceptions import HTTPException as StarletteHTTPException

from backend.core.config import get_settings

log = logging.getLogger("uavsim.api")


class APIError(Exception):
    """An error with a status code, a field path (may be empty) and a message."""

    def __init__(self, status_code: int, message: str, *, field: str = "") -> None:
        super().__init__(message)
        self.status_code = status_code
        self.message = message
        self.field = field


class NotFound(APIError):
    """404 for a missing resource."""

    def __init__(self, what: str, ident: object, *, field: str = "id") -> None:
        super().__init__(404, f"{what} {ident} not found", field=field)


class Conflict(APIError):
    """409 when the resource's state forbids the action."""

    def __init__(self, message: str, *, field: str = "status") -> None:
        super().__init__(409, message, field=field)


class BadRequest(APIError):
    """422 for a bad parameter or body field."""

    def __init__(self, field: str, message: str) -> None:
        super().__init__(422, message, field=field)


class FieldError(BaseModel):
    """One invalid field of a request (422 answers list every one)."""

    field: str
    message: str


class ErrorBody(BaseModel):
    """An error answer: `detail` is `field: message` (or the message alone when no field is at fault); a 422
    for a request that failed validation also lists every invalid field in `errors`."""

    detail: str
    field: str
    message: str
    errors: list[FieldError] | None = None


# Every API route may answer this while its database is down (documented once on the /api/v1 router).
UNAVAILABLE_RESPONSES: dict[int | str, dict[str, Any]] = {
    503: {
        "model": ErrorBody,
        "description": "the database cannot be reached right now; try again after `Retry-After` seconds",
        "headers": {"Retry-After": {"description": "seconds to wait", "schema": {"type": "integer"}}},
    }
}


def _body(field: str, message: str, errors: list[dict[str, Any]] | None = None) -> dict[str, Any]:
    detail = f"{field}: {message}" if field else message
    out: dict[str, Any] = {"detail": detail, "field": field, "message": message}
    if errors is not None:
        out["errors"] = errors
    return out


def _loc_field(loc: tuple[Any, ...] | list[Any]) -> str:
    parts = list(loc)
    if parts and parts[0] in ("body", "query", "path", "header", "cookie"):
        where = parts.pop(0)
        if not parts:
            return str(where)
    out = ""
    for p in parts:
        if isinstance(p, int):
            out += f"[{p}]"
        else:
            out += f".{p}" if out else str(p)
    return out


class RejectNul:
    """ASGI middleware: a NUL character in the path or a query parameter is a 422 naming it.

    No database stores NUL in text (PostgreSQL refuses it outright), so it is refused at the door, named,
    instead of failing deep in the driver.
    """

    def __init__(self, app: Any) -> None:
        self.app = app

    async def __call__(self, scope: dict[str, Any], receive: Any, send: Any) -> None:
        if scope["type"] == "http":
            field = _nul_field(scope)
            if field:
                resp = JSONResponse(_body(field, "must not contain NUL characters"), status_code=422)
                await resp(scope, receive, send)
                return
        await self.app(scope, receive, send)


def _nul_field(scope: dict[str, Any]) -> str:
    if "\x00" in unquote(scope.get("path", "")):
        return "path"
    qs = scope.get("query_string", b"").decode("latin-1")
    for name, value in parse_qsl(qs, keep_blank_values=True):
        if "\x00" in name or "\x00" in value:
            return name.replace("\x00", "") or "query"
    return ""


def install_error_handlers(app: FastAPI) -> None:
    """Register the handlers on `app`."""
    app.add_middleware(RejectNul)

    @app.exception_handler(DataError)
    async def _data_error(_: Request, exc: DataError) -> JSONResponse:
        # a value that passed validation but the database cannot store (e.g. NUL in a JSON string)
        reason = str(exc.orig).splitlines()[0] if exc.orig is not None else "invalid value"
        return JSONResponse(_body("body", f"a value cannot be stored: {reason}"), status_code=422)

    async def _unavailable(_: Request, exc: Exception) -> JSONResponse:
        # the database is down or restarting (docs/deploy.md "Outages"): a temporary state, not a server bug
        log.warning("database unavailable: %s", " ".join(str(exc).split())[:300])
        retry_after = str(get_settings().RETRY_AFTER_S)
        return JSONResponse(
            _body("", "database unavailable, try again later"), status_code=503, headers={"Retry-After": retry_after}
        )

    app.add_exception_handler(OperationalError, _unavailable)
    app.add_exception_handler(InterfaceError, _unavailable)

    @app.exception_handler(APIError)
    async def _api_error(_: Request, exc: APIError) -> JSONResponse:
        return JSONResponse(_body(exc.field, exc.message), status_code=exc.status_code)

    @app.exception_handler(RequestValidationError)
    async def _validation(_: Request, exc: RequestValidationError) -> JSONResponse:
        errs = [{"field": _loc_field(e.get("loc", ())), "message": str(e.get("msg", ""))} for e in exc.errors()]
        first = errs[0] if errs else {"field": "", "message": "invalid request"}
        return JSONResponse(_body(first["field"], first["message"], errs), status_code=422)

    @app.exception_handler(StarletteHTTPException)
    async def _http(_: Request, exc: StarletteHTTPException) -> JSONResponse:
        if exc.status_code == 400:  # FastAPI could not parse the body (bad JSON, bad form): bad input, named
            return JSONResponse(_body("body", f"cannot be read: {exc.detail}"), status_code=422)
        field = {401: "authorization", 403: "authorization", 413: "body"}.get(exc.status_code, "")
        return JSONResponse(
            _body(field, str(exc.detail)), status_code=exc.status_code, headers=getattr(exc, "headers", None)
        )

    @app.exception_handler(Exception)
    async def _unexpected(_: Request, exc: Exception) -> JSONResponse:
        log.exception("unhandled error")
        return JSONResponse(_body("", f"internal error: {type(exc).__name__}"), status_code=500)
