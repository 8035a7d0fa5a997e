"""Unit strings ("633 nm", "8 um", "30 deg") to SI floats, driven by the params schema.

A params schema marks a length property with ``"x-unit": "m"`` and an angle
with ``"x-unit": "rad"``. :func:`to_si` walks a parameter value alongside its
schema (nested objects, arrays, tuples given as ``prefixItems``) and converts
every string with a unit at such a place to a float in metres or radians.
Plain numbers are taken to be SI already; integers at a ``"type": "number"``
or ``x-unit`` place become floats, so ``1`` and ``1.0`` give the same cache
key. Conversion happens before schema validation, so ``"-3 mm"`` reaches the ``exclusiveMinimum`` check as -0.003.
"""

from __future__ import annotations

from stages.units import parse_quantity as _parse_quantity

from .errors import WorkflowError


def parse_quantity(text: str, unit: str, *, where: str = "value") -> float:
    """:func:`stages.units.parse_quantity`, its errors raised as :class:`WorkflowError`
    (one line to the user, exit code 2)."""
    try:
        return _parse_quantity(text, unit, where=where)
    except ValueError as exc:
        raise WorkflowError(str(exc)) from None


def to_si(value, schema: dict, *, where: str = "params"):
    """Return ``value`` with every unit string at an ``x-unit`` place converted to SI.

    Parameters
    ----------
    value : any
        A parameter value parsed from YAML (dicts, lists, numbers, strings).
    schema : dict
        The JSON Schema for ``value``. ``"x-unit"`` may sit on a number
        property, on an array (applies to every number inside it) or on
        ``items`` / ``prefixItems`` / nested ``properties``.
    where : str
        YAML path used in error messages.
    """
    if not isinstance(schema, dict):
        return value
    unit = schema.get("x-unit")
    if unit is not None:
        return _convert_all(value, unit, where)
    if isinstance(value, dict):
        props = schema.get("properties", {})
        extra = schema.get("additionalProperties")
        return {k: to_si(v, props.get(k, extra if isinstance(extra, dict) else {}), where=f"{where}.{k}")
                for k, v in value.items()}
    number = schema.get("type") == "number" or (
        isinstance(schema.get("type"), list) and "number" in schema["type"] and "integer" not in schema["type"])
    if number and _is_int(value):
        return float(value)
    if number and isinstance(value, str):
        try:
            return float(value)  # YAML 1.1 reads "1e-3" as a string
        except ValueError:
            return value
    if isinstance(value, (list, tuple)):
        prefix = schema.get("prefixItems", [])
        items = schema.get("items", {})
        return [to_si(v, prefix[i] if i < len(prefix) else items, where=f"{where}[{i}]")
                for i, v in enumerate(value)]
    return value


def _is_int(value):
    return isinstance(value, int) and not isinstance(value, bool)


def _convert_all(value, unit, where):
    if _is_int(value):
        return float(value)
    if isinstance(value, str):
        return parse_quantity(value, unit, where=where)
    if isinstance(value, (list, tuple)):
        return [_convert_all(v, unit, f"{where}[{i}]") for i, v in enumerate(value)]
    if isinstance(value, dict):
        return {k: _convert_all(v, unit, f"{where}.{k}") for k, v in value.items()}
    return value
