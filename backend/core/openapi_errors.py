"""The error answers in the OpenAPI document, as the handlers in `core/errors.py` really give them.

FastAPI documents only a 422 with its own body shape (`HTTPValidationError`, `detail` an array); every error
of this API is an `ErrorBody` (`detail` a string, `field`, `message`). This step, run once when the document
is built, documents on each operation the errors it can answer, so that a contract checker (schemathesis,
tests/backend/test_contract.py) holds the API to its document."""

from typing import Any

from backend.core.errors import ErrorBody

REF = "#/components/schemas/ErrorBody"
METHODS = ("get", "put", "post", "delete", "patch")
# who may call without a token: the probes and the sign-in itself
PUBLIC = ("/healthz", "/readyz", "/api/v1/auth/token")
DESCRIPTIONS = {
    401: "not signed in, or the token is invalid, expired or revoked",
    403: "signed in, but this role may not do this",
    404: "a resource named in the path (or, for a write, in the body) does not exist",
    409: "the resource's state forbids this action now",
    413: "the request body is larger than this route accepts",
    422: "a parameter or body field is invalid (`field` names it; `errors` lists every one)",
    429: "too many failed sign-ins: wait `Retry-After` seconds",
}


def _codes(path: str, method: str, op: dict[str, Any]) -> list[int]:
    codes = [422]
    if path.startswith("/api/v1") and path not in PUBLIC:
        codes += [401, 403]
    if "{" in path or method != "get":
        codes.append(404)
    if method != "get":
        codes.append(409)
    if "requestBody" in op:
        codes.append(413)
    if path == "/api/v1/auth/token":
        codes += [401, 429]
    return codes


def _no_nul(op: dict[str, Any]) -> None:
    # core/errors.py RejectNul refuses NUL in any path or query string; say so in each string's schema
    for param in op.get("parameters", []):
        schema = param.get("schema", {})
        for s in [schema, *schema.get("anyOf", [])]:
            if s.get("type") == "string" and "pattern" not in s and "enum" not in s and "format" not in s:
                s["pattern"] = "^[^\\x00]*$"


def document_errors(doc: dict[str, Any]) -> dict[str, Any]:
    """Document every operation's error answers as `ErrorBody`; drop FastAPI's unused validation schemas."""
    schemas = doc.setdefault("components", {}).setdefault("schemas", {})
    body = ErrorBody.model_json_schema(ref_template="#/components/schemas/{model}")
    schemas.update(body.pop("$defs", {}))
    schemas["ErrorBody"] = body
    content = {"application/json": {"schema": {"$ref": REF}}}
    for path, item in doc.get("paths", {}).items():
        for method, op in item.items():
            if method not in METHODS:
                continue
            _no_nul(op)
            responses = op.setdefault("responses", {})
            for code in _codes(path, method, op):
                if code == 422 or str(code) not in responses:
                    responses[str(code)] = {"description": DESCRIPTIONS[code], "content": content}
                else:  # a route's own description of this error is kept; its body is an ErrorBody
                    responses[str(code)]["content"] = content
    for name in ("HTTPValidationError", "ValidationError"):
        schemas.pop(name, None)
    return doc
