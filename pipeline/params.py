"""Stage parameters: unit strings to SI, defaults filled, schema validated, dataclass built.

The order matters and is the same for the CLI and the API:

1. reject unknown parameter names (naming the known ones),
2. convert unit strings at ``x-unit`` places to SI (:mod:`pipeline.units`),
3. fill defaults from the stage's dataclass (nested dicts merged key by key),
4. validate against the stage's JSON Schema (draft 2020-12),
5. build ``STAGE.params(**resolved)``; a ``ValueError`` or ``TypeError`` from
   its ``__post_init__`` is reported as a user error with the stage's path.

The resolved dict (plain JSON: lists, floats in SI) is what enters the cache key.
"""

from __future__ import annotations

import dataclasses
import json
from pathlib import Path

import jsonschema

from .errors import WorkflowError
from .units import to_si

#: Where stage params schemas live unless a stage module sets ``PARAMS_SCHEMA``.
DATA_SCHEMA = Path(__file__).resolve().parent.parent / "data_schema"

_OPS = {"exclusiveMinimum": ">", "minimum": ">=", "exclusiveMaximum": "<", "maximum": "<="}


def schema_path(module, stage) -> Path:
    """The params schema of a stage module.

    A module may set ``PARAMS_SCHEMA`` (a path, relative to the module's file);
    otherwise it is ``data_schema/params/<STAGE.name>.schema.json``.
    """
    override = getattr(module, "PARAMS_SCHEMA", None)
    if override is not None:
        path = Path(override)
        return path if path.is_absolute() else Path(module.__file__).resolve().parent / path
    return DATA_SCHEMA / "params" / f"{stage.name}.schema.json"


def load_schema(path: Path, *, where: str) -> dict:
    if not path.is_file():
        raise WorkflowError(f"{where}: the stage has no params schema at {path}; add it (see data_schema/params/)")
    with open(path, encoding="utf-8") as f:
        return json.load(f)


def plain_defaults(stage) -> dict:
    """The dataclass defaults as plain JSON values (tuples become lists)."""
    return json.loads(json.dumps(dataclasses.asdict(stage.params())))


def resolve_params(stage, schema: dict, raw: dict | None, *, where: str):
    """Resolve the YAML ``params`` of one stage; returns ``(resolved_dict, params_object)``.

    Parameters
    ----------
    stage : stages.contract.Stage
    schema : dict
        The stage's params JSON Schema.
    raw : dict or None
        Parameters as written in the workflow (after ``--set`` overrides).
    where : str
        YAML path of the params mapping, e.g. ``"stages.depth.params"``.
    """
    raw = dict(raw or {})
    defaults = plain_defaults(stage)
    unknown = sorted(set(raw) - set(defaults))
    if unknown:
        raise WorkflowError(
            f"{where}.{unknown[0]}: unknown parameter of stage {stage.name!r}; "
            f"known: {', '.join(sorted(defaults))}")
    converted = to_si(raw, schema, where=where)
    resolved = _merge(defaults, converted)
    validate(resolved, schema, where=where, shown=raw)
    try:
        obj = stage.params(**resolved)
    except (ValueError, TypeError) as exc:
        raise WorkflowError(f"{where}: {exc}") from None
    return resolved, obj


def _merge(defaults, given):
    out = dict(defaults)
    for k, v in given.items():
        out[k] = _merge(out[k], v) if isinstance(out.get(k), dict) and isinstance(v, dict) else v
    return out


def validate(instance, schema: dict, *, where: str, shown=None) -> None:
    """Validate ``instance`` against ``schema``; raise :class:`WorkflowError` with the YAML path.

    ``shown`` is the same document as the user wrote it (unit strings intact),
    used to quote the bad value as written ("-3 mm must be > 0").
    """
    validator = jsonschema.Draft202012Validator(schema)
    error = jsonschema.exceptions.best_match(validator.iter_errors(instance))
    if error is None:
        return
    raise WorkflowError(format_error(error, where=where, shown=shown))


def format_error(error, *, where: str, shown=None) -> str:
    """One line for a jsonschema error: ``<yaml path>: <bad value> <what is wrong>``."""
    path = where + "".join(f"[{p}]" if isinstance(p, int) else f".{p}" for p in error.absolute_path)
    value = _lookup(shown, error.absolute_path, error.instance)
    text = value if isinstance(value, str) else json.dumps(value, default=str)
    v = error.validator
    if v in _OPS:
        return f"{path}: {text} must be {_OPS[v]} {error.validator_value}"
    if v == "type":
        expected = error.validator_value
        expected = " or ".join(expected) if isinstance(expected, list) else expected
        return f"{path}: {text} has the wrong type; expected {expected}"
    if v == "enum":
        return f"{path}: {text} must be one of {', '.join(map(str, error.validator_value))}"
    if v == "const":
        return f"{path}: {text} must be {error.validator_value!r}"
    if v == "additionalProperties":
        allowed = sorted(error.schema.get("properties", {}))
        extra = sorted(set(error.instance) - set(allowed)) if isinstance(error.instance, dict) else []
        name = extra[0] if extra else "?"
        return f"{path}.{name}: unknown key; allowed here: {', '.join(allowed)}"
    return f"{path}: {error.message}"


def _lookup(doc, path, fallback):
    node = doc
    try:
        for p in path:
            node = node[p]
    except (KeyError, IndexError, TypeError):
        return fallback
    return node
