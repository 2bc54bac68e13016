"""A run's semantics (pure; no clock, no ROS): which step the world (hawkeye_sim.world) is at, who must answer it,
when it moves on, when a step is sent again, and when the run ends. Every time is given to it: `now_ns`, on the
clock that paces the run (a steady clock in the node; virtual time in the in-process mode). The sim node drives it
from its subscriptions and timers; the in-process mode from its lockstep loop, or from the virtual time of a run
over delayed and lossy links (hawkeye_tools.in_process, hawkeye_tools.in_process_linked). docs/design.md has the
protocol with a sequence diagram.

A USV answers step k once its ack stamped k has come and the cmd_vel last taken from it carries the ack's Twist.
- `lockstep`: step k+1 is taken once every USV has answered step k and, with an observer, the observer has taken
  step k-1 (so that it works beside step k rather than on the loop's path), or step k itself at the run's last
  step and after a rejoin. A step unanswered for `lockstep_timeout_s` is re-sent. A node of the run that announces
  itself (restarted) while a step has waited REJOIN_WAIT_S has the step re-sent at once and every REJOIN_WAIT_S
  until it is taken, and that step waits for the observer to take it too: the observer may match the new node's
  publishers after the sim has, and would otherwise miss its answer and hold back the next step for good.
- `realtime`: steps follow the clock, step k at k step_s from the start; a USV that has not answered the step in
  hand when the next is due counts a stale command.
An ack or an observer's report stamped ahead of the step in hand is refused (AHEAD_OF_STEP): it can only be a
stranger's, and would stand in for the real answer. The run ends once its last step is taken, as the pacing says.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

from hawkeye_common.timing import StepTrace
from hawkeye_sim.world import Advance, World

Answer = tuple[float, ...]  # what an ack and its cmd_vel must agree on (hawkeye_sim.world_messages.answer)
# Why an ack or the observer's report was refused: no node answers, or has taken, a step the sim has not published.
AHEAD_OF_STEP = "stamp ahead of the step in hand"
REJOIN_WAIT_S = 0.25  # a lockstep step must have waited this long before a node's announcement re-sends it


@dataclass(frozen=True)
class Waiting:
    """Whom a step waits for: the USVs (0-based) that have not answered it, and whether the observer has not taken
    what it must."""

    usvs: tuple[int, ...]
    observer: bool


def _nothing(*_args: object) -> None:
    return None


class RunCore:
    """Runs `world` (module docstring). `publish()` sends the world's present step (the first, the next or again);
    `on_advance(advance)` hears what each step of the world did; `on_finish()` is called once at the run's end.
    `observer`: an observer must keep up (lockstep). `trace`: the marks of each step (hawkeye_common.timing), on
    the clock of `now_ns`."""

    def __init__(self, world: World, publish: Callable[[], None], *, observer: bool = False,
                 trace: StepTrace | None = None, on_advance: Callable[[Advance], None] = _nothing,
                 on_finish: Callable[[], None] = _nothing) -> None:
        self.world = world
        self._publish, self._on_advance, self._on_finish = publish, on_advance, on_finish
        self.observer = observer
        self.trace = trace or StepTrace(None)
        self.lockstep = world.cfg.pacing == "lockstep"
        n = world.n_usv
        self._command: list[Answer | None] = [None] * n  # each USV's last cmd_vel taken
        self._ack: list[tuple[int, Answer] | None] = [None] * n  # each USV's last ack: (stamp ns, Twist)
        self._observed_ns: int | None = None  # the newest step the observer has taken
        self._step_ns = world.plant.cfg.step_ns
        self._timeout_ns = round(world.cfg.lockstep_timeout_s * 1e9)
        self._rejoin_ns = round(REJOIN_WAIT_S * 1e9)
        self.started = False
        self.done = False
        self.rejoining = False  # a node announced itself while the step in hand waited
        self.started_ns = 0  # when the run started
        self.sent_ns = 0  # when the step in hand was last sent
        self.stale = 0  # real time: answers that had not come when the next step was due
        self.resends = 0

    @property
    def t_ns(self) -> int:
        """The step in hand (ns of sim time)."""
        return self.world.plant.t_ns

    # --- events -----------------------------------------------------------------------------------------------
    def start(self, now_ns: int) -> None:
        """Every node the run waits for is there: the first step goes out (once)."""
        if not self.started:
            self.started, self.started_ns = True, now_ns
            self._send(now_ns)

    def command(self, i: int, v: float, w: float, answer: Answer, now_ns: int) -> str | None:
        """USV i's cmd_vel (v m/s, w rad/s; `answer`, the whole Twist) has arrived; None when the world took it,
        else why it was refused (hawkeye_sim.world)."""
        refused = self.world.command(i, v, w, now_ns)
        if refused is None:
            self._command[i] = answer
            self._maybe_advance(now_ns)
        return refused

    def ack(self, i: int, stamp_ns: int, answer: Answer, now_ns: int) -> str | None:
        """USV i's ack of the step at `stamp_ns`, answered with `answer`; None when taken, else AHEAD_OF_STEP."""
        if stamp_ns > self.t_ns:
            return AHEAD_OF_STEP
        self._ack[i] = (stamp_ns, answer)
        self.trace.mark(stamp_ns, f"ack_{i + 1}", now_ns)
        self._maybe_advance(now_ns)
        return None

    def observed(self, stamp_ns: int, now_ns: int) -> str | None:
        """The observer has taken the whole step at `stamp_ns`; None when taken, else AHEAD_OF_STEP."""
        if stamp_ns > self.t_ns:
            return AHEAD_OF_STEP
        self._observed_ns = stamp_ns if self._observed_ns is None else max(self._observed_ns, stamp_ns)
        self._maybe_advance(now_ns)
        return None

    def rejoin(self, now_ns: int) -> bool:
        """A node of the run announced itself with a publisher matched on each of its subscriptions: in lockstep,
        if the step in hand has waited REJOIN_WAIT_S, the node was restarted and can take the step if it is sent
        again. Whether it rejoins (the step is then re-sent, and again at each `resend_for_rejoin`)."""
        if not self.lockstep or not self.started or self.done or now_ns - self.sent_ns < self._rejoin_ns:
            return False
        self.rejoining = True
        self.resend_for_rejoin(now_ns)
        return True

    def resend_for_rejoin(self, now_ns: int) -> None:
        """Re-send the step a node rejoined at, if it has waited REJOIN_WAIT_S since it was last sent: the node's
        subscriptions have matched, but the writers at their other ends, and the readers of its answers, may match
        it a little later."""
        if self.rejoining and not self.done and now_ns - self.sent_ns >= self._rejoin_ns:
            self.resends += 1
            self._send(now_ns)

    def check_timeout(self, now_ns: int) -> Waiting | None:
        """In lockstep, re-send the step in hand if it has waited more than lockstep_timeout_s since it was last
        sent; whom it waited for, None if it was not re-sent."""
        if not self.lockstep or not self.started or self.done or now_ns - self.sent_ns <= self._timeout_ns:
            return None
        waiting = self.waiting()
        self.resends += 1
        self._send(now_ns)
        return waiting

    def tick(self, now_ns: int) -> None:
        """In real time, take every step due by `now_ns` (step k at k step_s after the start; at least the first):
        a late tick catches up instead of letting the run fall behind."""
        if self.lockstep or not self.started or self.done:
            return
        due = max((now_ns - self.started_ns) // self._step_ns, 1)
        while self.world.plant.k < due and not self.done:
            self.stale += sum(not self.answered(i) for i in range(self.world.n_usv))
            self._advance_or_finish(now_ns)

    # --- state ------------------------------------------------------------------------------------------------
    def answered(self, i: int) -> bool:
        """USV i has answered the step in hand, and the cmd_vel of that answer has been taken."""
        ack, command = self._ack[i], self._command[i]
        return ack is not None and command is not None and ack[0] == self.t_ns and ack[1] == command

    def observer_keeps_up(self) -> bool:
        """The observer has the step before the one in hand (the one in hand at the last step or a rejoin)."""
        if not self.observer:
            return True
        whole = self.world.is_last or self.rejoining
        needed = self.t_ns if whole else self.t_ns - self._step_ns
        return needed < 0 or (self._observed_ns is not None and self._observed_ns >= needed)

    def waiting(self) -> Waiting:
        """Whom the step in hand waits for."""
        usvs = tuple(i for i in range(self.world.n_usv) if not self.answered(i))
        return Waiting(usvs, not self.observer_keeps_up())

    def run_values(self, wall_s: float) -> dict[str, object]:
        """The values of the end-of-run report (hawkeye_sim.world.World.run_values), `wall_s` the run's wall time."""
        return self.world.run_values(wall_s, self.stale, self.resends)

    # --- steps ------------------------------------------------------------------------------------------------
    def _maybe_advance(self, now_ns: int) -> None:
        if not self.lockstep or not self.started or self.done:
            return
        if self.observer_keeps_up() and all(self.answered(i) for i in range(self.world.n_usv)):
            self._advance_or_finish(now_ns)

    def _advance_or_finish(self, now_ns: int) -> None:
        """The last step ends the run once it is taken, so that every node has processed it."""
        if self.world.is_last:
            self.done = True
            self._on_finish()
            return
        self.rejoining = False
        self._on_advance(self.world.advance())
        self.trace.mark(self.t_ns, "start", now_ns)
        self._send(now_ns)

    def _send(self, now_ns: int) -> None:
        self._publish()
        self.sent_ns = now_ns
        self.world.published(now_ns)
