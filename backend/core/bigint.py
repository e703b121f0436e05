"""64-bit integers in the API's JSON as decimal strings: a JavaScript number keeps 53 bits, so a run seed
such as 6569863346532939966 read by a browser as a number comes back as 6569863346532940000 and no longer
reproduces its run. Requests still accept either form (pydantic reads "123" as 123)."""

from typing import Annotated, Any

from pydantic import PlainSerializer, WithJsonSchema

Int64Str = Annotated[
    int,
    PlainSerializer(str, return_type=str, when_used="json"),
    WithJsonSchema({"type": "string", "pattern": "^[0-9]+$", "description": "a 64-bit integer as a decimal string"}),
]


def seed_as_string(spec: dict[str, Any]) -> dict[str, Any]:
    """A stored spec with its `seed` as a decimal string (a copy; the stored spec is untouched)."""
    if isinstance(spec.get("seed"), int):
        return {**spec, "seed": str(spec["seed"])}
    return spec
