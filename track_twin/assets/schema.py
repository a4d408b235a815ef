"""The export's JSON Schemas (``track_twin/data/schemas``) and a validator of the subset they use.

Keywords implemented (JSON Schema 2020-12 meaning): ``type`` (one or a list), ``enum``,
``const``, ``pattern`` (``re.search``), ``minimum``, ``maximum``, ``minLength``, ``minItems``,
``maxItems``, ``items``, ``required``, ``properties``, ``additionalProperties: false`` and
``$ref`` to ``#/$defs/NAME``.  A keyword outside this subset in a schema is an error, so a
schema cannot silently ask for more than is checked.
"""

from __future__ import annotations

import csv
import io
import json
import re
from pathlib import Path
from typing import Any

from ..core.errors import InputError

__all__ = ["SCHEMA_DIR", "load_schema", "parse_csv", "validate"]

SCHEMA_DIR = Path(__file__).resolve().parent.parent / "data" / "schemas"
_KNOWN = {"$schema", "title", "description", "$defs", "type", "enum", "const", "pattern", "minimum", "maximum",
          "minLength", "minItems", "maxItems", "items", "required", "properties", "additionalProperties", "$ref"}
_TYPES = {"string": str, "object": dict, "array": list, "boolean": bool, "null": type(None)}


def load_schema(name: str) -> dict:
    """The committed schema ``name`` (``segment_row``, ``exception_row``, ``segments_geojson``)."""
    return json.loads((SCHEMA_DIR / f"{name}.schema.json").read_text(encoding="utf-8"))


def _is(value: Any, t: str) -> bool:
    if t == "number":
        return isinstance(value, (int, float)) and not isinstance(value, bool)
    if t == "integer":
        return isinstance(value, int) and not isinstance(value, bool)
    return isinstance(value, _TYPES[t])


def validate(value: Any, schema: dict, root: dict | None = None, where: str = "$") -> None:
    """Raise :class:`InputError` naming the first place where ``value`` breaks ``schema``."""
    root = root or schema
    unknown = set(schema) - _KNOWN
    if unknown:
        raise InputError(f"schema keyword(s) {sorted(unknown)} not implemented")
    if "$ref" in schema:
        ref = schema["$ref"]
        if not ref.startswith("#/$defs/"):
            raise InputError(f"schema $ref {ref!r} not implemented")
        validate(value, root["$defs"][ref.split("/")[-1]], root, where)
    if "type" in schema:
        types = schema["type"] if isinstance(schema["type"], list) else [schema["type"]]
        if not any(_is(value, t) for t in types):
            raise InputError(f"{where}: {value!r} is not of type {' or '.join(types)}")
    if "enum" in schema and value not in schema["enum"]:
        raise InputError(f"{where}: {value!r} is not one of {schema['enum']}")
    if "const" in schema and value != schema["const"]:
        raise InputError(f"{where}: {value!r} is not {schema['const']!r}")
    if isinstance(value, str):
        if "pattern" in schema and not re.search(schema["pattern"], value):
            raise InputError(f"{where}: {value!r} does not match {schema['pattern']}")
        if len(value) < schema.get("minLength", 0):
            raise InputError(f"{where}: {value!r} is shorter than {schema['minLength']}")
    if _is(value, "number"):
        if "minimum" in schema and value < schema["minimum"]:
            raise InputError(f"{where}: {value!r} is below {schema['minimum']}")
        if "maximum" in schema and value > schema["maximum"]:
            raise InputError(f"{where}: {value!r} is above {schema['maximum']}")
    if isinstance(value, list):
        if len(value) < schema.get("minItems", 0) or len(value) > schema.get("maxItems", len(value)):
            raise InputError(f"{where}: {len(value)} items, outside {schema.get('minItems', 0)}.."
                             f"{schema.get('maxItems', 'any')}")
        if "items" in schema:
            for i, v in enumerate(value):
                validate(v, schema["items"], root, f"{where}[{i}]")
    if isinstance(value, dict):
        for k in schema.get("required", []):
            if k not in value:
                raise InputError(f"{where}: `{k}` is missing")
        props = schema.get("properties", {})
        for k, v in value.items():
            if k in props:
                validate(v, props[k], root, f"{where}.{k}")
            elif schema.get("additionalProperties", True) is False:
                raise InputError(f"{where}: `{k}` is not allowed")


def parse_csv(text: str, schema: dict) -> list[dict]:
    """Rows of a CSV (header = column names) typed by ``schema``'s properties: an empty cell is
    ``None`` where the schema allows null, a number where it asks for one; then validated.

    Raises
    ------
    InputError
        A header that is not the schema's columns in order, a cell that is not a number where
        one is required, or a row that breaks the schema.
    """
    reader = csv.reader(io.StringIO(text))
    header = next(reader)
    props = schema["properties"]
    if header != list(props):
        raise InputError(f"CSV header {header} is not the schema's columns {list(props)}")
    rows = []
    for n, cells in enumerate(reader, start=2):
        row = {}
        for k, cell in zip(header, cells):
            types = props[k].get("type", "string")
            types = types if isinstance(types, list) else [types]
            if cell == "" and "null" in types:
                row[k] = None
            elif "number" in types:
                try:
                    row[k] = float(cell)
                except ValueError:
                    raise InputError(f"line {n}: `{k}` {cell!r} is not a number") from None
            else:
                row[k] = cell
        validate(row, schema, where=f"line {n}")
        rows.append(row)
    return rows
