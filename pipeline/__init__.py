"""holoflow's engine: workflows, cache keys, the zarr store, scheduling and the CLI.

It knows no optics: stages (``stages/``) declare what they compute, the
engine decides what to compute, where it lives and when it is done.

>>> import pipeline
>>> run = pipeline.run("workflows/demo.yaml")          # doctest: +SKIP
>>> run.nodes["depth"].key, run.nodes["depth"]["disparity"].shape   # doctest: +SKIP
"""

from .errors import UserError, WorkflowError
from .runner import NodeHandle, Run, run
from .workflow import load as load_workflow

__all__ = ["run", "Run", "NodeHandle", "load_workflow", "UserError", "WorkflowError"]
