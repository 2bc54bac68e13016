"""The run's processes, started and watched: each node's output prefixed with its name, a dead stage started again
after its delay (RespawnPolicy, as a ROS launch file's `respawn` and `respawn_delay`), Ctrl-C / SIGTERM forwarded to
every process, escalating to SIGTERM (after the node has logged its Python stack) and SIGKILL for one that does not
exit."""

from __future__ import annotations

import ctypes
import functools
import os
import signal
import subprocess
import sys
import threading
import time
from dataclasses import dataclass, field

from hawkeye_common.node_main import STACK_DUMP_SIGNAL
from hawkeye_tools.bringup.plan import BACKGROUND_POLICY, Process

STACK_DUMP_WAIT_S = 0.5  # for a stuck node's stack to reach the log before it is sent SIGTERM
RESTART_WINDOW_S = 60.0  # wall time over which --max-restarts counts a node's deaths
EVALUATOR_TIMEOUT_S = 30.0  # after the sim's end, for the evaluator to write its metrics
_POLICIES = {"batch": getattr(os, "SCHED_BATCH", None), "idle": getattr(os, "SCHED_IDLE", None)}


@dataclass
class Child:
    """One process of the run: a node, or a container of `nodes`; `policy`: "other", "batch" or "idle";
    `respawn`: started again when it dies (RespawnPolicy)."""

    name: str
    argv: list[str]
    proc: subprocess.Popen | None = None
    reader: threading.Thread | None = None
    expected_exit: bool = False
    policy: str = "other"
    nodes: list[str] = field(default_factory=list)
    stage: bool = False
    respawn: bool = False
    restarts: int = 0
    deaths: list[float] = field(default_factory=list)  # monotonic s
    respawn_at: float | None = None  # monotonic s

    @classmethod
    def of(cls, process: Process) -> Child:
        return cls(process.name, list(process.argv), policy=process.policy, nodes=list(process.nodes),
                   stage=process.stage, respawn=process.respawn)


@dataclass(frozen=True)
class RespawnPolicy:
    """When a dead child marked `respawn` starts again: `delay_s` after its death, unless that would be more than
    `max_restarts` restarts within `window_s` (then the run stops)."""

    delay_s: float = 0.5
    max_restarts: int = 3
    window_s: float = RESTART_WINDOW_S


def _child_setup(policy: str) -> None:
    """In the child before exec: get SIGTERM if the launcher dies, even by SIGKILL (Linux prctl
    PR_SET_PDEATHSIG), so that no node outlives it and keeps publishing into a later run's graph; and take its
    scheduling policy (inherited across exec and by every thread the node starts)."""
    try:
        ctypes.CDLL("libc.so.6", use_errno=True).prctl(1, signal.SIGTERM)
    except OSError:
        pass
    if policy == "other":
        return
    try:
        os.sched_setscheduler(0, _POLICIES[policy], os.sched_param(0))
    except (AttributeError, TypeError, OSError):  # a system without the policy
        if policy == BACKGROUND_POLICY:
            os.nice(10)


def _pump(child: Child, width: int) -> None:
    assert child.proc is not None and child.proc.stdout is not None
    prefix = f"[{child.name}]".ljust(width)
    for line in child.proc.stdout:
        sys.stdout.write(f"{prefix} {line}")
        sys.stdout.flush()


def _exit_status(code: int) -> str:
    if code < 0:
        try:
            return f"killed by {signal.Signals(-code).name}"
        except ValueError:
            return f"killed by signal {-code}"
    return f"exited with code {code}"


class Launcher:
    def __init__(self, children: list[Child], respawn: RespawnPolicy | None = None) -> None:
        self.children = children
        self.respawn = respawn or RespawnPolicy()
        self.interrupted = False
        self._env: dict[str, str] = {}
        self._width = 0

    def start(self, env: dict[str, str]) -> None:
        self._env = env
        self._width = max(len(c.name) for c in self.children) + 2
        for c in self.children:
            self._spawn(c)

    def _spawn(self, c: Child) -> None:
        c.proc = subprocess.Popen(c.argv, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True,
                                  bufsize=1, env=self._env, start_new_session=True,
                                  preexec_fn=functools.partial(_child_setup, c.policy))
        c.reader = threading.Thread(target=_pump, args=(c, self._width), daemon=True)
        c.reader.start()

    def child(self, name: str) -> Child:
        return next(c for c in self.children if c.name == name)

    def supervise(self, now: float) -> str | None:
        """Restart the dead children that respawn, once their delay is over; None, or why the run must stop: a
        child that died and does not respawn, or that died more than max_restarts times within the window."""
        policy = self.respawn
        for c in self.children:
            if c.respawn_at is not None:
                if now >= c.respawn_at:
                    c.respawn_at = None
                    c.restarts += 1
                    self._spawn(c)
                    print(f"[bringup] {c.name} restarted (pid {c.proc.pid}), restart {c.restarts}", flush=True)
                continue
            if c.proc is None or c.proc.poll() is None or c.expected_exit:
                continue
            status = _exit_status(c.proc.returncode)
            if not c.respawn:
                return f"{c.name} {status}"
            c.deaths = [t for t in c.deaths if now - t <= policy.window_s] + [now]
            if len(c.deaths) > policy.max_restarts:
                return (f"{c.name} {status}: {len(c.deaths)} deaths within {policy.window_s:g} s, more than "
                        f"--max-restarts {policy.max_restarts}: not restarting it again")
            c.respawn_at = now + policy.delay_s
            print(f"[bringup] {c.name} {status}; restarting it in {policy.delay_s:g} s", flush=True)
        return None

    def stop(self, grace_s: float = 10.0) -> None:
        """Stop every child; the recorder last, so that it takes in the others' final messages and reports."""
        for c in self.children:
            c.respawn_at = None
        last = [c for c in self.children if c.name == "recorder"]
        self._stop([c for c in self.children if c not in last], grace_s)
        self._stop(last, grace_s)
        for c in self.children:
            if c.reader is not None:
                c.reader.join(timeout=1.0)

    @staticmethod
    def _stop(children: list[Child], grace_s: float) -> None:
        """SIGINT the running ones, then SIGTERM, then SIGKILL, each after a grace period."""
        for sig, wait in ((signal.SIGINT, grace_s), (signal.SIGTERM, 2.0), (signal.SIGKILL, 2.0)):
            running = [c for c in children if c.proc is not None and c.proc.poll() is None]
            if not running:
                break
            names = ", ".join(c.name for c in running)
            if sig == signal.SIGTERM:
                print(f"[bringup] {names} still running {grace_s:g} s after SIGINT; where each is stuck:", flush=True)
                Launcher._signal(running, STACK_DUMP_SIGNAL)
                time.sleep(STACK_DUMP_WAIT_S)
            if sig != signal.SIGINT:
                print(f"[bringup] {names} still running: sending {signal.Signals(sig).name}", flush=True)
            for c in running:
                c.expected_exit = True
            Launcher._signal(running, sig)
            deadline = time.monotonic() + wait
            while time.monotonic() < deadline and any(c.proc.poll() is None for c in running):
                time.sleep(0.05)

    @staticmethod
    def _signal(children: list[Child], sig: int) -> None:
        for c in children:
            try:
                c.proc.send_signal(sig)
            except ProcessLookupError:
                pass


def watch(launcher: Launcher) -> str | None:
    """Supervise a started run until it ends: None when the evaluator has written its metrics after the sim's last
    step (or the run was interrupted: `launcher.interrupted`), else why it failed."""
    sim, evaluator = launcher.child("sim"), launcher.child("evaluator")
    sim.expected_exit = evaluator.expected_exit = True
    sim_done_at: float | None = None
    while not launcher.interrupted:
        time.sleep(0.05)
        failed = launcher.supervise(time.monotonic())
        if failed:
            return failed
        if sim.proc.poll() not in (None, 0):
            return f"sim failed with code {sim.proc.returncode}"
        if sim_done_at is None and sim.proc.poll() == 0:
            sim_done_at = time.monotonic()
        if sim_done_at is not None and time.monotonic() - sim_done_at > EVALUATOR_TIMEOUT_S:
            return f"evaluator did not finish within {EVALUATOR_TIMEOUT_S:g} s after the sim"
        if evaluator.proc.poll() is not None:
            return None if evaluator.proc.returncode == 0 else f"evaluator failed with code {evaluator.proc.returncode}"
    return None
