"""The shipped protocol schema (``briq/data/protocol.schema.json``), as validators.

Nothing here knows a reply's fields: the reply kinds are the schema's ``$defs``
named ``*_reply``, told apart by their ``type`` constant, so a schema that grows
(new fields, new kinds) is checked as it stands.
"""

from __future__ import annotations

from functools import cache
from typing import Any

from jsonschema import Draft202012Validator

from briq import codec
from briq.data import Kind, load


def _schema_from_data(d: Any, source: str) -> dict[str, Any]:
    if not isinstance(d, dict):
        raise ValueError(f"{source}: expected an object at the top")
    return d


SCHEMAS: Kind[dict[str, Any]] = Kind(
    "schema", "briq.data", ("protocol.schema",), (".json",), _schema_from_data,
    lambda source, problem: ValueError(f"{source}: {problem}"),
)  # fmt: skip


def load_schema() -> dict[str, Any]:
    """The protocol's JSON Schema as shipped with this briq (parsed once, strictly)."""
    return load(SCHEMAS, "protocol.schema")


def _validator(schema: dict[str, Any], ref: str | None) -> Draft202012Validator:
    if ref is None:
        return Draft202012Validator(schema)
    return Draft202012Validator(
        {"$schema": schema.get("$schema"), "$defs": schema["$defs"], "$ref": f"#/$defs/{ref}"}
    )


@cache
def _reply_validators() -> dict[str, tuple[tuple[str, Draft202012Validator], ...]]:
    """Per reply ``type``, every ``*_reply`` definition of that type (modes may add their own)."""
    schema = load_schema()
    out: dict[str, tuple[tuple[str, Draft202012Validator], ...]] = {}
    for name, sub in schema.get("$defs", {}).items():
        const = sub.get("properties", {}).get("type", {}).get("const")
        if name.endswith("_reply") and isinstance(const, str):
            out[const] = (*out.get(const, ()), (name, _validator(schema, name)))
    return out


@cache
def _message_validator() -> Draft202012Validator:
    return _validator(load_schema(), None)


def _first_error(v: Draft202012Validator, value: Any) -> str | None:
    errors = sorted(v.iter_errors(value), key=lambda e: list(e.absolute_path))
    if not errors:
        return None
    e = errors[0]
    where = "/".join(str(p) for p in e.absolute_path) or "(top)"
    return f"at {where}: {e.message}"


def decode(raw: bytes) -> tuple[Any, str | None]:
    """A line's JSON value by briq's strict codec, or (None, what is wrong)."""
    try:
        return codec.loads(raw), None
    except codec.JsonError as exc:
        return None, str(exc)


def reply_problem(value: Any) -> str | None:
    """What makes ``value`` not a reply of the shipped schema, or None."""
    kinds = _reply_validators()
    if not isinstance(value, dict):
        return f"expected a JSON object, got {type(value).__name__}"
    typ = value.get("type")
    if typ not in kinds:
        return f"type {codec.dumps(typ)} is not a reply kind of the schema ({', '.join(kinds)})"
    problems = []
    for name, v in kinds[typ]:  # valid if any definition of its type accepts it
        err = _first_error(v, value)
        if err is None:
            return None
        problems.append(f"not a valid {name} {err}")
    return "; ".join(problems)


def message_problem(value: Any) -> str | None:
    """What makes ``value`` not an input message of the shipped schema, or None."""
    err = _first_error(_message_validator(), value)
    return None if err is None else f"not a valid message {err}"
