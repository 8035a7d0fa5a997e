"""Cache keys: canonical JSON, the golden key, and what changes a key."""

import hashlib

import pytest

from pipeline.keys import KEY_FORMAT, canonical_json, node_key

BASE = dict(stage="depth_field", version="1", params={"steps": 32, "wavelength": 6.33e-07, "grid": [5, 5]},
            inputs={"lightfield": "ab" * 32}, sources={"data/a.png": "cd" * 32})


def test_canonical_json_is_sorted_compact_utf8():
    assert canonical_json({"b": (1, 2.5), "a": "µ", "c": {"z": None, "y": True}}) == \
        '{"a":"µ","b":[1,2.5],"c":{"y":true,"z":null}}'.encode()


def test_canonical_json_refuses_nan():
    with pytest.raises(ValueError, match="non-finite"):
        canonical_json({"x": float("nan")})


def test_golden_key():
    # Pins the key recipe of ARCHITECTURE.md. If this fails you changed every key in every
    # store: bump KEY_FORMAT on purpose and update the value, never silently.
    expected_json = ('{"inputs":{"lightfield":"' + "ab" * 32 + '"},"key_format":1,"params":{"grid":[5,5],'
                     '"steps":32,"wavelength":6.33e-07},"sources":{"data/a.png":"' + "cd" * 32 + '"},'
                     '"stage":"depth_field","version":"1"}')
    assert KEY_FORMAT == 1
    assert node_key(**BASE) == hashlib.sha256(expected_json.encode()).hexdigest()
    assert node_key(**BASE) == "e64bec5279e9ea1fbb31db529582dfdf3269977abb8689158d8f19a7b7362599"


@pytest.mark.parametrize("change", [
    {"version": "2"}, {"stage": "depth"}, {"params": {"steps": 33, "wavelength": 6.33e-07, "grid": [5, 5]}},
    {"inputs": {"lightfield": "ef" * 32}}, {"sources": {"data/a.png": "00" * 32}},
])
def test_every_part_enters_the_key(change):
    assert node_key(**{**BASE, **change}) != node_key(**BASE)


def test_key_ignores_dict_order_and_tuple_vs_list():
    a = node_key(**{**BASE, "params": {"grid": (5, 5), "wavelength": 6.33e-07, "steps": 32}})
    assert a == node_key(**BASE)
