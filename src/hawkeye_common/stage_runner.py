"""A stage (hawkeye_common.stage) over its inputs as they arrive, without ROS: every input judged where it arrives
and joined by stamp, the stage stepped, its answer published and kept for a re-sent step. Every time is given to
it: `clock_ns`, the node's clock (sim time, or the system clock; None on sim time before the first /clock), and
`steady_ns`, a steady clock for what waits in real time. StageNode drives it from a node's subscriptions, clock and
timer; the in-process mode from the virtual time of a run whose links delay and lose messages
(hawkeye_tools.in_process). A stage so answers the same whatever runs it.

A message is refused (counted by the driver, `refuse`) when its port cannot read it, when its stamp is older than
the last step taken (for a latched input: than the message kept) or more than `lead_ns` ahead of the clock. On sim
time a step is taken only once the clock has reached its stamp (`hold`).

A stage is stepped on a stamp once every input of it has come. A stage with a `policy` (FramePolicy; the
controller's is hawkeye_control.input_loss) may have a stamp stepped with part of its inputs, stepped again with what
comes late, answered without a step, or a safe state published: the runner calls the policy at each event and does
what it asks, and counts what it did (AnswerCounts).
"""

from __future__ import annotations

from collections.abc import Callable, Hashable, Mapping
from dataclasses import dataclass
from typing import Any, Protocol

from hawkeye_common import cdr
from hawkeye_common import conversions as cv
from hawkeye_common.lockstep import AHEAD_OF_CLOCK, StampJoin
from hawkeye_common.stage import Answer, Logger, Port, Stage
from hawkeye_common.timing import StepTrace

# Reasons for refusing a message besides the join's (hawkeye_common.lockstep): its port cannot read it, or reads a
# value beyond the bounds of hawkeye_common.conversions; a latched input's stamp is older than the one its node keeps.
MALFORMED = "malformed"
IMPLAUSIBLE = "implausible value"
OLDER_THAN_KEPT = "stamp older than the message kept"
STEP_REFUSED = "(step)"  # the topic under which a node counts the stamps its stage refused as a whole
REFUSED_BY_STAGE = "inputs refused by the stage"
CLOCK_HISTORY = 64  # stamps whose arrival of the clock is kept, for their frames' ages (3 s at 20 Hz)
WHOLE, PARTIAL, CORRECTED = "whole", "partial", "corrected"


@dataclass
class AnswerCounts:
    """What a runner did with the frames its clock reached: stepped with every input, partially, stepped again with a
    late input (corrected), answered blind; and how far a blind answer went beyond the last frame stepped (s)."""

    frames: int = 0
    whole: int = 0
    partial: int = 0
    corrected: int = 0
    blind: int = 0
    longest_blind_s: float = 0.0

    def as_dict(self) -> dict[str, int | float]:
        return {"frames": self.frames, "whole": self.whole, "partial": self.partial, "corrected": self.corrected,
                "blind": self.blind, "longest_blind_s": round(self.longest_blind_s, 6)}


class FramePolicy(Protocol):
    """When a stage steps a stamp that lacks inputs, steps one again, answers one without a step or publishes a
    safe state. The runner calls it at each event; every time it needs is the runner's (`now_ns`, `clock_ns`)."""

    watch_period_s: float  # > 0: the driver calls `watch` this often on the node's clock

    def bind(self, runner: StageRunner) -> None:
        """The runner it decides for."""

    def late(self, key: Hashable, stamp_ns: int, value: Any) -> bool:
        """`key`'s value of `stamp_ns` has come: True if the policy took it (a stamp stepped again)."""

    def arrived(self, key: Hashable, stamp_ns: int) -> None:
        """`key`'s value of `stamp_ns` joined the stamp's other inputs."""

    def completed(self, stamp_ns: int, msgs: Mapping[Hashable, Any]) -> None:
        """`stamp_ns` is about to be stepped on `msgs` (all its inputs, or what the policy had the join release)."""

    def poll(self) -> None:
        """Do what is due at the runner's `now_ns`."""

    def deadline(self) -> int | None:
        """The steady ns at which `poll` has something to do, None while nothing waits."""

    def watch(self, clock_ns: int) -> None:
        """The node's clock is at `clock_ns` (called every watch_period_s)."""


class StageRunner:
    """Runs `stage` (module docstring). `publish(index, msg)` sends a message of output port `index`;
    `extras(answer)` the extra ports' messages of an answer, if anybody listens; `refuse(topic, reason, detail)`
    counts and logs a refused message; `topics` are the ports' topics as resolved (key -> name, for those lines).
    `sim_time`: the node runs on sim time (steps wait for the clock). `counts` says what it did."""

    def __init__(self, stage: Stage, publish: Callable[[int, Any], None], refuse: Callable[[str, str, str], None],
                 topics: Mapping[Hashable, str], log: Logger, *, lead_ns: int, sim_time: bool,
                 extras: Callable[[Answer], None] = lambda answer: None, trace: StepTrace | None = None) -> None:
        self.stage = stage
        self.publish, self._refuse, self._extras = publish, refuse, extras
        self._topics, self.log = topics, log
        self._lead_ns = lead_ns
        self.trace = trace or StepTrace(None)
        self.join = StampJoin(stage.inputs, self._on_complete, self._repeat, lead_ns=lead_ns, hold=sim_time)
        self.sim_time = sim_time
        self._latched: dict[Hashable, Any] = {key: None for key in stage.latched}
        self._latched_ns: dict[Hashable, int] = {}
        self._cached: list[Any] = []  # the last answer's messages, for a re-sent step
        self.counts = AnswerCounts()
        self.answered_ns: int | None = None  # stamp of the last step the stage answered
        # Before the first step, inputs are missed since the node began: on sim time from its first /clock, which
        # for a node restarted in the middle of a run is where it joins (`started` for the system clock).
        self.since_ns: int | None = None
        self.clock_ns: int | None = None  # the newest stamp the clock reached
        self._reached: dict[int, int] = {}  # stamp -> steady ns when the clock reached it
        self.now_ns = 0  # steady ns of the event in hand
        self.answered_at: int | None = None  # steady ns of the last answer published (a step's, or the policy's)
        self._counted: dict[int, None] = {}  # the frames counted last, in order
        # The node puts latest_only around it: a stage that falls behind skips to its newest complete stamp.
        self.on_complete: Callable[[int, Mapping[Hashable, Any], str], None] = self.step
        stage.frame_age_s = self.frame_age_s
        self.policy: FramePolicy | None = stage.policy
        if self.policy is not None:
            self.policy.bind(self)

    # --- events -----------------------------------------------------------------------------------------------
    def started(self, clock_ns: int) -> None:
        """The node began at `clock_ns` on the system clock: its inputs are missed from then."""
        if self.since_ns is None:
            self.since_ns = clock_ns

    def take(self, key: Hashable, msg: Any, clock_ns: int | None, steady_ns: int) -> None:
        """Input `key`'s message (or its CDR, for a raw port) has arrived."""
        self.now_ns = steady_ns
        read = self._read(self.stage.inputs[key], msg, self._topics[key])
        if read is None:
            return
        stamp_ns, value = read
        policy = self.policy
        if policy is not None and policy.late(key, stamp_ns, value):
            return
        refused = self.join.add(key, stamp_ns, value, clock_ns)
        if refused is not None:
            self._refuse(self._topics[key], refused, f"stamped {stamp_ns * 1e-9:.3f} s")
        elif policy is not None:
            policy.arrived(key, stamp_ns)

    def take_latched(self, key: Hashable, msg: Any, clock_ns: int | None) -> None:
        """Latched input `key`'s message has arrived: kept as the latest, if its stamp is not older than the one
        kept and not more than the lead ahead of the clock."""
        topic = self._topics[key]
        read = self._read(self.stage.latched[key], msg, topic)
        if read is None:
            return
        stamp_ns, value = read
        if clock_ns is not None and stamp_ns > clock_ns + self._lead_ns:
            self._refuse(topic, AHEAD_OF_CLOCK, f"stamped {stamp_ns * 1e-9:.3f} s")
            return
        if key in self._latched_ns and stamp_ns < self._latched_ns[key]:
            self._refuse(topic, OLDER_THAN_KEPT, f"stamped {stamp_ns * 1e-9:.3f} s")
            return
        self._latched_ns[key] = stamp_ns
        first = self._latched[key] is None
        self._latched[key] = value
        if first and all(v is not None for v in self._latched.values()):
            self.join.retry()  # a stamp completed before this first message is still pending

    def clock(self, clock_ns: int, steady_ns: int) -> None:
        """The node's clock (sim time) has reached `clock_ns`: a step whose inputs came before it is taken now."""
        self.now_ns = steady_ns
        if self.since_ns is None:
            self.since_ns = clock_ns
        if self.clock_ns is None or clock_ns > self.clock_ns:
            self.clock_ns = clock_ns
            self._count_frame(clock_ns)
            self._reached[clock_ns] = steady_ns
            while len(self._reached) > CLOCK_HISTORY:
                del self._reached[next(iter(self._reached))]
        self.join.advance(clock_ns)

    def poll(self, steady_ns: int) -> None:
        """Do what the policy has due at `steady_ns`."""
        self.now_ns = steady_ns
        if self.policy is not None:
            self.policy.poll()

    def deadline(self) -> int | None:
        """The steady ns at which `poll` has something to do, None while nothing waits."""
        return None if self.policy is None else self.policy.deadline()

    def watch(self, clock_ns: int) -> None:
        """The node's clock is at `clock_ns`: the policy's watch (its input timeout)."""
        if self.policy is not None:
            self.policy.watch(clock_ns)

    def frame_age_s(self, stamp_ns: int) -> float:
        """Steady time from the clock's reaching `stamp_ns` to the event in hand (0 if it has not been seen: a stamp
        from the future, or a node on the system clock)."""
        reached = self._reached.get(stamp_ns)
        return 0.0 if reached is None else max(self.now_ns - reached, 0) * 1e-9

    # --- steps ------------------------------------------------------------------------------------------------
    def step(self, stamp_ns: int, msgs: Mapping[Hashable, Any], kind: str = WHOLE,
             steady_ns: int | None = None) -> None:
        """Step the stage on `msgs` (and the latched inputs) and publish its answer (`steady_ns`: for a step that
        was deferred, when it runs)."""
        if steady_ns is not None:
            self.now_ns = steady_ns
        self.trace.mark(stamp_ns, "start")
        answer = self.stage.step(stamp_ns, {**msgs, **self._latched})
        if answer is None:
            self._refuse(STEP_REFUSED, REFUSED_BY_STAGE, f"stamped {stamp_ns * 1e-9:.3f} s")
            return
        setattr(self.counts, kind, getattr(self.counts, kind) + 1)
        self._count_frame(stamp_ns)  # the clock's first stamp (0) is no jump of it
        self._cached = list(answer.messages)
        if len(self._cached) != len(self.stage.outputs):
            raise ValueError(f"{len(self._cached)} messages for {len(self.stage.outputs)} output ports")
        self._send_cached()
        self.answered_ns = stamp_ns
        self.trace.mark(stamp_ns, "answered")
        self._extras(answer)
        self.trace.end(stamp_ns)

    def _on_complete(self, stamp_ns: int, msgs: Mapping[Hashable, Any]) -> bool:
        waiting = [self._topics[k] for k, v in self._latched.items() if v is None]
        if waiting:
            self.log.info(f"waiting for {', '.join(waiting)}", throttle_duration_sec=2.0)
            return False  # keep the inputs: the first latched message retries them
        self.trace.mark(stamp_ns, "ready")
        if self.policy is not None:
            self.policy.completed(stamp_ns, msgs)
        self.on_complete(stamp_ns, msgs, WHOLE if len(msgs) == len(self.stage.inputs) else PARTIAL)
        return True

    def _count_frame(self, stamp_ns: int) -> None:
        """Count a frame once, whether the clock reached it first or its step came first."""
        recent = self._counted
        if stamp_ns in recent or (len(recent) >= CLOCK_HISTORY and stamp_ns < next(iter(recent))):
            return
        recent[stamp_ns] = None
        self.counts.frames += 1
        while len(recent) > CLOCK_HISTORY:
            del recent[next(iter(recent))]

    def _send_cached(self) -> None:
        for index, msg in enumerate(self._cached):
            self.publish(index, msg)
        self.answered_at = self.now_ns

    def _repeat(self, _stamp_ns: int) -> None:
        self._send_cached()

    def _read(self, port: Port, msg: Any, topic: str) -> tuple[int, Any] | None:
        """The header stamp (ns) of `msg` and what `port` reads of it, or None with the message refused."""
        try:
            stamp_ns = cdr.header_stamp_ns(msg) if port.raw else cv.to_ns(msg.header.stamp)
            return stamp_ns, port.take(msg)
        except cv.ImplausibleError as exc:
            self._refuse(topic, IMPLAUSIBLE, str(exc))
        except (ValueError, AttributeError) as exc:
            self._refuse(topic, MALFORMED, str(exc))
        return None
