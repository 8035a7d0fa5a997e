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

import math
import re

from .errors import WorkflowError

#: Factor to SI of every accepted unit symbol, per SI unit.
UNITS = {
    "m": {"pm": 1e-12, "nm": 1e-9, "um": 1e-6, "µm": 1e-6, "μm": 1e-6, "mm": 1e-3,
          "cm": 1e-2, "dm": 1e-1, "m": 1.0, "km": 1e3},
    "rad": {"rad": 1.0, "mrad": 1e-3, "urad": 1e-6, "µrad": 1e-6, "μrad": 1e-6,
            "deg": math.pi / 180.0, "°": math.pi / 180.0},
}

_QUANTITY = re.compile(r"^\s*([-+]?(?:\d+\.?\d*|\.\d+)(?:[eE][-+]?\d+)?)\s*([^\d\s.+-][^\s]*)?\s*$")


def parse_quantity(text: str, unit: str, *, where: str = "value") -> float:
    """Convert ``"633 nm"`` (or ``"0.5"``) to a float in the SI ``unit`` ("m" or "rad").

    Raises
    ------
    WorkflowError
        Not a number with a known unit of that dimension; the message names
        ``where``, the text and the accepted units.
    """
    accepted = UNITS.get(unit)
    if accepted is None:
        raise WorkflowError(f"{where}: schema x-unit {unit!r} is not one of {sorted(UNITS)}")
    match = _QUANTITY.match(text)
    symbol = match.group(2) if match else None
    if match is None or (symbol is not None and symbol not in accepted):
        kind = "a length" if unit == "m" else "an angle"
        raise WorkflowError(
            f"{where}: {text!r} is not {kind}; write a number with one of the units "
            f"{', '.join(accepted)} (e.g. '633 nm' or '30 deg'), or a plain number in {unit}")
    return float(match.group(1)) * (accepted[symbol] if symbol else 1.0)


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
