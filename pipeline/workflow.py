"""Workflow YAML: load, apply ``--set`` overrides, validate, resolve stages, order them.

A workflow is validated against ``data_schema/workflow.schema.json``; each
stage's ``uses`` names a module ``stages.<uses>`` (or, failing that, a fully
qualified importable module such as ``mypkg.mystage``) declaring ``STAGE``;
its params are resolved by :mod:`pipeline.params`; ``inputs`` are checked
against the stage's declared input slots; the stages are ordered so every
stage comes after its inputs (a cycle is an error naming it). Every mistake is
a :class:`~pipeline.errors.WorkflowError` whose message starts with the YAML
path.
"""

from __future__ import annotations

import copy
import hashlib
import importlib
import json
import re
from dataclasses import dataclass, field
from pathlib import Path

import yaml

from stages.contract import Stage

from .errors import WorkflowError
from .keys import canonical_json
from .params import DATA_SCHEMA, load_schema, resolve_params, schema_path, validate

WORKFLOW_SCHEMA = DATA_SCHEMA / "workflow.schema.json"
DEFAULT_STORE = "./.holoflow"
_STAGES_DIR = Path(__file__).resolve().parent.parent / "stages"


@dataclass
class StageSpec:
    """One stage of a workflow, resolved."""

    id: str
    uses: str
    module: str
    stage: Stage
    raw_params: dict
    params: dict
    params_obj: object
    inputs: dict
    exports: list = field(default_factory=list)


@dataclass
class Workflow:
    """A loaded workflow: stages in dependency order plus run settings."""

    stages: dict
    store: str
    executor: str | None
    doc: dict
    source: str

    @property
    def workflow_id(self) -> str:
        """Identity used to find this workflow's unfinished runs (its file, or its text)."""
        return hashlib.sha256(self.source.encode()).hexdigest()[:16]


def load(workflow, *, overrides=None) -> Workflow:
    """Load a workflow from a path or a dict, apply overrides and resolve every stage.

    Parameters
    ----------
    workflow : str, Path or dict
        A YAML file or an already parsed document.
    overrides : iterable of str or dict, optional
        ``"stage.param=value"`` strings (value parsed as YAML; dotted paths
        reach into nested params) or a dict ``{"stage.param": value}``.
    """
    if isinstance(workflow, dict):
        doc, source = copy.deepcopy(workflow), "dict:" + hashlib.sha256(canonical_json(workflow)).hexdigest()
    else:
        path = Path(workflow)
        doc, source = read_yaml(path), str(path.resolve())
    apply_overrides(doc, overrides)
    validate(doc, load_schema(WORKFLOW_SCHEMA, where="workflow"), where="workflow", shown=doc)
    specs = {}
    for sid in order(doc["stages"]):
        specs[sid] = resolve_stage(sid, doc["stages"][sid])
    return Workflow(stages=specs, store=doc.get("store", DEFAULT_STORE),
                    executor=doc.get("executor"), doc=doc, source=source)


def read_yaml(path: Path) -> dict:
    if not path.is_file():
        raise WorkflowError(f"{path}: no such workflow file")
    try:
        with open(path, encoding="utf-8") as f:
            doc = yaml.safe_load(f)
    except yaml.YAMLError as exc:
        mark = getattr(exc, "problem_mark", None)
        where = f" at line {mark.line + 1}, column {mark.column + 1}" if mark else ""
        problem = getattr(exc, "problem", None) or str(exc)
        raise WorkflowError(f"{path}: malformed YAML{where}: {problem}; fix the syntax there") from None
    if not isinstance(doc, dict):
        raise WorkflowError(f"{path}: a workflow is a YAML mapping with 'schema_version' and 'stages', "
                            f"not {type(doc).__name__}")
    return doc


def parse_override(text: str):
    """``"depth.steps=64"`` → ``("depth", ["steps"], 64)``; the value is parsed as YAML."""
    name, sep, value = text.partition("=")
    parts = name.strip().split(".")
    if not sep or len(parts) < 2 or not all(parts):
        raise WorkflowError(f"--set {text!r}: write STAGE.PARAM=VALUE, e.g. --set depth.steps=64")
    try:
        parsed = yaml.safe_load(value) if value.strip() else ""
    except yaml.YAMLError:
        parsed = value
    return parts[0], parts[1:], parsed


def apply_overrides(doc: dict, overrides) -> None:
    if not overrides:
        return
    if isinstance(overrides, dict):
        items = []
        for name, value in overrides.items():
            parts = str(name).split(".")
            if len(parts) < 2:
                raise WorkflowError(f"override {name!r}: write 'stage.param'")
            items.append((parts[0], parts[1:], value))
    else:
        items = [parse_override(o) for o in overrides]
    stages = doc.get("stages") if isinstance(doc.get("stages"), dict) else {}
    for sid, path, value in items:
        if sid not in stages:
            raise WorkflowError(f"--set {sid}.{'.'.join(path)}: no stage {sid!r} in the workflow "
                                f"(stages: {', '.join(stages) or 'none'})")
        if not isinstance(stages[sid], dict):
            continue
        node = stages[sid].setdefault("params", {})
        if node is None:
            node = stages[sid]["params"] = {}
        for p in path[:-1]:
            node = node.setdefault(p, {})
            if not isinstance(node, dict):
                raise WorkflowError(f"--set {sid}.{'.'.join(path)}: {p!r} is not a mapping")
        node[path[-1]] = value


def order(stages: dict) -> list:
    """Stage ids so that every stage follows its inputs; a cycle or unknown input is an error."""
    for sid, st in stages.items():
        for slot, up in (st.get("inputs") or {}).items():
            if up not in stages:
                raise WorkflowError(f"stages.{sid}.inputs.{slot}: no stage {up!r} in the workflow "
                                    f"(stages: {', '.join(stages)})")
    done, result = set(), []

    def visit(sid, trail):
        if sid in done:
            return
        if sid in trail:
            cycle = trail[trail.index(sid):] + [sid]
            raise WorkflowError(f"stages.{sid}.inputs: cycle {' -> '.join(cycle)}; "
                                f"a stage cannot depend on its own output")
        for up in (stages[sid].get("inputs") or {}).values():
            visit(up, trail + [sid])
        done.add(sid)
        result.append(sid)

    for sid in stages:
        visit(sid, [])
    return result


def import_stage(uses: str, *, where: str):
    """Import the module ``uses`` names and return ``(module, module_name, STAGE)``."""
    module = None
    for name in (f"stages.{uses}", uses):
        try:
            module = importlib.import_module(name)
            break
        except ModuleNotFoundError as exc:
            if exc.name is None or not (name == exc.name or name.startswith(exc.name + ".")):
                raise  # the module exists but one of its imports is missing: a bug
    if module is None:
        known = ", ".join(available_stages()) or "none yet"
        raise WorkflowError(f"{where}: unknown stage {uses!r} (no module stages.{uses} or {uses}); "
                            f"available: {known}")
    stage = getattr(module, "STAGE", None)
    if not isinstance(stage, Stage):
        raise WorkflowError(f"{where}: module {module.__name__} declares no STAGE = Stage(...)")
    return module, module.__name__, stage


def available_stages() -> list[str]:
    """``uses`` names of the modules under ``stages/`` that declare ``STAGE`` (found without importing)."""
    names = []
    for path in sorted(_STAGES_DIR.rglob("*.py")):
        try:
            text = path.read_text(encoding="utf-8")
        except OSError:
            continue
        if re.search(r"^STAGE\s*=", text, re.M):
            rel = path.relative_to(_STAGES_DIR).with_suffix("")
            names.append(".".join(p for p in rel.parts if p != "__init__"))
    return names


def resolve_stage(sid: str, st: dict) -> StageSpec:
    where = f"stages.{sid}"
    module, module_name, stage = import_stage(st["uses"], where=f"{where}.uses")
    schema = load_schema(schema_path(module, stage), where=f"{where}.uses")
    params, obj = resolve_params(stage, schema, st.get("params"), where=f"{where}.params")
    inputs = dict(st.get("inputs") or {})
    slots = {i.name: i for i in stage.inputs}
    for slot in inputs:
        if slot not in slots:
            raise WorkflowError(f"{where}.inputs.{slot}: stage {stage.name!r} has no input {slot!r}; "
                                f"its inputs: {', '.join(slots) or 'none'}")
    for slot, inp in slots.items():
        if slot not in inputs and not inp.optional:
            raise WorkflowError(f"{where}.inputs: input {slot!r} of stage {stage.name!r} is not wired; "
                                f"add inputs: {{{slot}: <stage id>}}")
    return StageSpec(id=sid, uses=st["uses"], module=module_name, stage=stage,
                     raw_params=json.loads(json.dumps(st.get("params") or {})), params=params,
                     params_obj=obj, inputs=inputs, exports=list(st.get("exports") or []))
