"""Toy stages for the engine tests, used through fully qualified ``uses:``
(e.g. ``uses: tests.engine.toystages.ramp``). Each module sets
``PARAMS_SCHEMA`` to the schema file beside it."""
