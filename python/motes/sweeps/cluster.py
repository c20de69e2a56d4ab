"""What a sweep gives every worker once: its :class:`~motes.sweeps.task.Common`
part, as a Dask worker plugin.

The scheduler keeps the plugin and sets it up on every worker that joins,
a worker restarted after it was killed included, so the tasks need no
dependency on data that lives on one worker (the scheduler would send every
task there) and no copy of it each. Imported only when a sweep runs.
"""

from __future__ import annotations

from typing import Any

from distributed.diagnostics.plugin import WorkerPlugin

from motes.sweeps import task
from motes.sweeps.task import Common

__all__ = ["Shared"]


class Shared(WorkerPlugin):
    """Puts a sweep's common part in the worker's :data:`motes.sweeps.task.COMMONS`."""

    def __init__(self, key: str, common: Common) -> None:
        self.name = key
        self.key = key
        self.common = common

    def setup(self, worker: Any) -> None:
        task.COMMONS[self.key] = self.common
        # what every run needs, loaded now rather than in the first run
        import motes.runner
        import motes.scene  # noqa: F401

    def teardown(self, worker: Any) -> None:
        task.COMMONS.pop(self.key, None)
