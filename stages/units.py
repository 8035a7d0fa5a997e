"""Quantities with units ("633 nm", "8 um", "30 deg") to SI floats: the one parser.

The engine converts workflow parameters with it (``pipeline/units.py``, driven
by the params schemas' ``"x-unit"``); source stages use it for lengths in
their own sidecar files. Metres and radians are the SI units here.
"""

from __future__ import annotations

import math
import re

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
    ValueError
        Not a number with a known unit of that dimension; the message names
        ``where``, the text and the accepted units.
    """
    accepted = UNITS.get(unit)
    if accepted is None:
        raise ValueError(f"{where}: unit {unit!r} is not one of {sorted(UNITS)}")
    match = _QUANTITY.match(text)
    symbol = match.group(2) if match else None
    if match is None or (symbol is not None and symbol not in accepted):
        kind = "a length" if unit == "m" else "an angle"
        raise ValueError(
            f"{where}: {text!r} is not {kind}; write a number with one of the units "
            f"{', '.join(accepted)} (e.g. '633 nm' or '30 deg'), or a plain number in {unit}")
    return float(match.group(1)) * (accepted[symbol] if symbol else 1.0)
