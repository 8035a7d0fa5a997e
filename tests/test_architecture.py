"""Layering and stage declarations, checked over whatever stage modules exist.

* Nothing under ``stages/`` imports zarr, dask, distributed or ``pipeline``
  (stages compute; the engine stores and schedules).
* Every module under ``stages/`` with a top-level ``STAGE = ...`` declares a
  :class:`stages.contract.Stage` with a non-empty version, a dataclass of
  params whose every field has a default, and a draft 2020-12 params schema
  (``data_schema/params/<name>.schema.json``) whose properties are exactly the
  dataclass fields, with the same defaults (tuples compared as lists).
"""

import ast
import dataclasses
import importlib
import json
from pathlib import Path

import jsonschema
import pytest

from pipeline.params import schema_path
from stages.contract import Stage

ROOT = Path(__file__).resolve().parent.parent
STAGES = ROOT / "stages"
FORBIDDEN = ("zarr", "dask", "distributed", "pipeline")


def stage_files():
    return sorted(p for p in STAGES.rglob("*.py") if "__pycache__" not in p.parts)


def module_name(path: Path) -> str:
    parts = path.relative_to(ROOT).with_suffix("").parts
    return ".".join(parts[:-1] if parts[-1] == "__init__" else parts)


def imported_roots(tree):
    for node in ast.walk(tree):
        if isinstance(node, ast.Import):
            for alias in node.names:
                yield node.lineno, alias.name.split(".")[0]
        elif isinstance(node, ast.ImportFrom) and node.level == 0 and node.module:
            yield node.lineno, node.module.split(".")[0]
        elif isinstance(node, ast.Call) and getattr(node.func, "attr", getattr(node.func, "id", None)) in (
                "import_module", "__import__") and node.args and isinstance(node.args[0], ast.Constant):
            yield node.lineno, str(node.args[0].value).split(".")[0]


def declares_stage(tree) -> bool:
    return any(isinstance(n, (ast.Assign, ast.AnnAssign)) and any(
        isinstance(t, ast.Name) and t.id == "STAGE" for t in (n.targets if isinstance(n, ast.Assign) else [n.target]))
        for n in tree.body)


TREES = {p: ast.parse(p.read_text(encoding="utf-8"), filename=str(p)) for p in stage_files()}
STAGE_MODULES = [module_name(p) for p, tree in TREES.items() if declares_stage(tree)]


def test_scan_sees_the_stages_package():
    assert STAGES / "contract.py" in TREES


@pytest.mark.parametrize("path", list(TREES), ids=lambda p: str(p.relative_to(ROOT)))
def test_stages_never_import_the_store_or_scheduler(path):
    bad = [(line, root) for line, root in imported_roots(TREES[path]) if root in FORBIDDEN]
    assert not bad, f"{path.relative_to(ROOT)} imports {bad}: stages compute, pipeline/ stores and schedules"


def plain(value):
    return json.loads(json.dumps(value))


@pytest.mark.parametrize("name", STAGE_MODULES)
def test_stage_declaration(name):
    module = importlib.import_module(name)
    stage = module.STAGE
    assert isinstance(stage, Stage), f"{name}.STAGE is not a stages.contract.Stage"
    assert isinstance(stage.version, str) and stage.version.strip(), f"{name}: STAGE.version is empty"
    assert dataclasses.is_dataclass(stage.params)
    fields = dataclasses.fields(stage.params)
    undefaulted = [f.name for f in fields if f.default is dataclasses.MISSING
                   and f.default_factory is dataclasses.MISSING]
    assert not undefaulted, f"{name}: params without defaults: {undefaulted}"
    path = schema_path(module, stage)
    assert path.is_file(), f"{name}: no params schema at {path}"
    schema = json.loads(path.read_text(encoding="utf-8"))
    assert schema.get("$schema") == "https://json-schema.org/draft/2020-12/schema"
    jsonschema.Draft202012Validator.check_schema(schema)
    props = schema.get("properties", {})
    assert set(props) == {f.name for f in fields}, (
        f"{name}: schema properties {sorted(props)} != dataclass fields {sorted(f.name for f in fields)}")
    defaults = plain(dataclasses.asdict(stage.params()))
    for field, default in defaults.items():
        assert "default" in props[field], f"{name}: schema property {field!r} has no default"
        assert plain(props[field]["default"]) == default, (
            f"{name}.{field}: schema default {props[field]['default']!r} != dataclass default {default!r}")
    jsonschema.Draft202012Validator(schema).validate(defaults)
