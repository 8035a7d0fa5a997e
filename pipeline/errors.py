"""Errors the engine reports to people (one line, exit code 2) rather than as bugs.

Every :class:`UserError` carries a message that names what was wrong (the YAML
path, the bad value) and what to do. The CLI prints it on one line and exits
with :data:`EXIT_USER`; any other exception is a bug and keeps its traceback.
"""

from __future__ import annotations

#: Exit status for a user mistake (bad workflow, bad input, locked node, ...).
EXIT_USER = 2


class UserError(Exception):
    """A mistake in the workflow, the command line or the inputs, not in the code."""

    def __str__(self):
        # Always one line: a multi-line cause is folded.
        return " ".join(str(self.args[0] if self.args else "").split())


class WorkflowError(UserError, ValueError):
    """The workflow YAML or its overrides are invalid; the message starts with the YAML path."""


class StoreError(UserError):
    """The store cannot be used (not writable, node not found, ...)."""


class LockError(StoreError):
    """A node is locked by another run."""


class CorruptChunkError(StoreError):
    """A chunk failed its checksum (or is truncated); the tile was dropped for recomputation."""

    def __init__(self, message, *, node_path=None, array=None):
        super().__init__(message)
        self.node_path = node_path
        self.array = array


class StageError(UserError, ValueError):
    """A stage rejected its parameters or inputs (a ``ValueError``), or an external fault
    (``stages.contract.ExternalFault``: a device that stopped answering) ended a tile."""
