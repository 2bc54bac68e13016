"""Where a node's time goes, per step: wall-clock marks per stamp and the process's CPU time, written at exit when
`HAWKEYE_TRACE_DIR` is set (the launcher sets it; hawkeye_eval.step_timing reads the traces).

A mark is the steady clock (CLOCK_MONOTONIC, one clock for every process of the host, so marks of two nodes can be
compared) at a named point of a step: `ready` (the step's inputs complete), `start` and `end` of the node's work
(`end` after its answer is published), or an arrival such as `ack_1`. Each `end` also takes the process's CPU time
(every thread: the middleware's too), so CPU per step is the CPU spent between the first and the last `end` over
the steps between them. Marks cost about a microsecond; nothing is kept unless the trace is written.
"""

from __future__ import annotations

import json
import os
import time
from pathlib import Path

import numpy as np

TRACE_DIR_ENV = "HAWKEYE_TRACE_DIR"


def trace_file(directory: Path, node: str) -> Path:
    """The trace file of the node of fully qualified name `node` in `directory`."""
    return directory / (node.strip("/").replace("/", ".") + ".npz")


class StepTrace:
    """Marks per stamp of one node (module docstring). Disabled (every call returns at once) without a file."""

    def __init__(self, path: Path | None) -> None:
        self.path = path
        self._marks: dict[str, dict[int, int]] = {}
        self._cpu: dict[int, int] = {}

    @classmethod
    def from_environment(cls, node: str) -> StepTrace:
        directory = os.environ.get(TRACE_DIR_ENV)
        return cls(trace_file(Path(directory), node) if directory else None)

    @property
    def enabled(self) -> bool:
        return self.path is not None

    def mark(self, stamp_ns: int, name: str, at_ns: int | None = None) -> None:
        """The steady clock now (or `at_ns`, ns of time.monotonic_ns) as `name` of step `stamp_ns`; the first mark
        of a name per stamp is kept (a re-sent step does not move it)."""
        if self.path is not None:
            self._marks.setdefault(name, {}).setdefault(stamp_ns, time.monotonic_ns() if at_ns is None else at_ns)

    def end(self, stamp_ns: int) -> None:
        """Mark the `end` of the step's work and take the process's CPU time."""
        if self.path is not None and stamp_ns not in self._cpu:
            self.mark(stamp_ns, "end")
            self._cpu[stamp_ns] = time.process_time_ns()

    def write(self, notes: dict | None = None) -> Path | None:
        """Write the trace (npz: `stamp_ns` and, per mark name, ns with -1 where a stamp has none; `cpu_ns`; `pid`,
        which nodes of one process share; `notes`, a JSON text of what the node counted besides) and return its
        path; None when disabled or empty."""
        if self.path is None or not self._cpu:
            return None
        stamps = np.array(sorted({s for marks in self._marks.values() for s in marks}), dtype=np.int64)
        columns = {name: np.array([marks.get(int(s), -1) for s in stamps], dtype=np.int64)
                   for name, marks in self._marks.items()}
        columns["cpu_ns"] = np.array([self._cpu.get(int(s), -1) for s in stamps], dtype=np.int64)
        self.path.parent.mkdir(parents=True, exist_ok=True)
        np.savez(self.path, stamp_ns=stamps, pid=np.array(os.getpid()), notes=np.array(json.dumps(notes or {})),
                 **columns)
        return self.path
