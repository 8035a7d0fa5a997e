"""stages.units: the one quantity parser (the engine and the light-field sidecar both use it)."""

import math

import pytest

from stages.units import parse_quantity


@pytest.mark.parametrize("text, unit, value", [
    ("633 nm", "m", 633e-9), ("8 um", "m", 8e-6), ("8µm", "m", 8e-6), ("-3 mm", "m", -3e-3),
    ("0.5", "m", 0.5), ("1e-3 m", "m", 1e-3), ("30 deg", "rad", math.pi / 6), ("2 mrad", "rad", 2e-3)])
def test_quantities_convert_to_si(text, unit, value):
    assert parse_quantity(text, unit) == pytest.approx(value, rel=1e-12)


@pytest.mark.parametrize("text, unit", [("3 deg", "m"), ("5 nm", "rad"), ("1.2.3 mm", "m"), ("mm", "m")])
def test_wrong_dimension_or_no_number_names_where_and_the_units(text, unit):
    with pytest.raises(ValueError, match=rf"^sidecar\.baseline: '{text}' is not"):
        parse_quantity(text, unit, where="sidecar.baseline")
