"""A stage (hawkeye_common.stage) over its inputs as they arrive, without ROS: every input judged where it arrives
and joined by stamp, the stage stepped, its answer published and kept for a re-sent step. Every time is given to
it: `clock_ns`, the node's clock (sim time, or the system clock; None on sim time before the first /clock), and
`steady_ns`, a steady clock for what waits in real time. StageNode drives it from a node's subscriptions, clock and
timer; the in-process mode from the virtual time of a run whose links delay and lose messages
(hawkeye_tools.in_process). A stage so answers the same whatever runs it.

A message is refused (counted by the driver, `refuse`) when its port cannot read it, when its stamp is older than
the last step taken (for a latched input: than the message kept) or more than `lead_ns` ahead of the clock. On sim
time a step is taken only once the clock has reached its stamp (`hold`).

When the stage steps a stamp (hawkeye_common.stage.Stage has the parameters):
- whole: every input of the stamp has come;
- partial (`partial_after_s` > 0): the stamp's first input came that long ago, or an input of `sufficient` came:
  it is stepped with what came, the rest taken as lost on its way;
- corrected: an input of the last stamp stepped partially comes after all, late rather than lost: the stage steps
  that stamp again with it (a stage that keeps state takes its partial step back first). An input older than the
  last step taken is refused; only what is newer than what the stage has acted on is taken;
- blind (`blind_after_s` > 0, sim time): nothing has been published for that long and the clock has reached a frame
  newer than the last stepped, of which nothing has come: the stage publishes `blind(stamp)` (no step is taken, and
  what comes of that frame later is stepped as usual).
"""

from __future__ import annotations

from collections.abc import Callable, Hashable, Mapping
from dataclasses import dataclass
from typing import Any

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


class StageRunner:
    """Runs `stage` (module docstring). `publish(index, msg)` sends a message of output port `index`;
    `extras(answer)` the extra ports' messages of an answer, if anybody listens; `refuse(topic, reason, detail)`
    counts and logs a refused message; `topics` are the ports' topics as resolved (key -> name, for those lines).
    `sim_time`: the node runs on sim time (steps wait for the clock; blind answers). `counts` says what it did."""

    def __init__(self, stage: Stage, publish: Callable[[int, Any], None], refuse: Callable[[str, str, str], None],
                 topics: Mapping[Hashable, str], log: Logger, *, lead_ns: int, sim_time: bool,
                 extras: Callable[[Answer], None] = lambda answer: None, trace: StepTrace | None = None) -> None:
        self.stage = stage
        self._publish, self._refuse, self._extras = publish, refuse, extras
        self._topics, self.log = topics, log
        self._lead_ns = lead_ns
        self.trace = trace or StepTrace(None)
        self.join = StampJoin(stage.inputs, self._on_complete, self._repeat, lead_ns=lead_ns, hold=sim_time)
        self._partial_ns = round(stage.partial_after_s * 1e9)
        self._blind_ns = round(stage.blind_after_s * 1e9) if sim_time else 0
        self._latched: dict[Hashable, Any] = {key: None for key in stage.latched}
        self._latched_ns: dict[Hashable, int] = {}
        self._cached: list[Any] = []  # the last answer's messages, for a re-sent step
        self.counts = AnswerCounts()
        self.answered_ns: int | None = None  # stamp of the last step the stage answered
        # Before the first step, inputs are missed since the node began: on sim time from its first /clock, which
        # for a node restarted in the middle of a run is where it joins (`started` for the system clock).
        self.since_ns: int | None = None
        self.timed_out = False
        self._partial: dict[Hashable, Any] | None = None  # the last stamp's inputs, while it lacks some
        self._first_input: dict[int, int] = {}  # pending stamp -> steady ns when its first input came
        self._clock_ns: int | None = None  # the newest stamp the clock reached
        self._reached: dict[int, int] = {}  # stamp -> steady ns when the clock reached it
        self._now_ns = 0  # steady ns of the event in hand
        self._answered_at: int | None = None  # steady ns of the last answer published (a step's or blind)
        self._blind_stamp: int | None = None  # the last frame answered blind (or found with nothing to go on)
        self._counted: dict[int, None] = {}  # the frames counted last, in order
        # The node puts latest_only around it: a stage that falls behind skips to its newest complete stamp.
        self.on_complete: Callable[[int, Mapping[Hashable, Any], str], None] = self.step
        if stage.wants_frame_age:
            stage.frame_age_s = self.frame_age_s

    # --- events -----------------------------------------------------------------------------------------------
    def started(self, clock_ns: int) -> None:
        """The node began at `clock_ns` on the system clock: its inputs are missed from then."""
        if self.since_ns is None:
            self.since_ns = clock_ns

    def take(self, key: Hashable, msg: Any, clock_ns: int | None, steady_ns: int) -> None:
        """Input `key`'s message (or its CDR, for a raw port) has arrived."""
        self._now_ns = steady_ns
        read = self._read(self.stage.inputs[key], msg, self._topics[key])
        if read is None:
            return
        stamp_ns, value = read
        if self._partial is not None and stamp_ns == self.join.last_completed and key not in self._partial:
            self._correct(key, stamp_ns, value)
            return
        refused = self.join.add(key, stamp_ns, value, clock_ns)
        if refused is not None:
            self._refuse(self._topics[key], refused, f"stamped {stamp_ns * 1e-9:.3f} s")
        elif self._partial_ns > 0 and stamp_ns in self.join.incomplete():
            if key in self.stage.sufficient:
                self.join.complete_partial(stamp_ns)
            else:
                self._first_input.setdefault(stamp_ns, steady_ns)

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
        self._now_ns = steady_ns
        if self.since_ns is None:
            self.since_ns = clock_ns
        if self._clock_ns is None or clock_ns > self._clock_ns:
            self._clock_ns = clock_ns
            self._count_frame(clock_ns)
            self._reached[clock_ns] = steady_ns
            while len(self._reached) > CLOCK_HISTORY:
                del self._reached[next(iter(self._reached))]
        self.join.advance(clock_ns)

    def poll(self, steady_ns: int) -> None:
        """Do what is due at `steady_ns`: the partial steps and the blind answer whose waits are over."""
        self._now_ns = steady_ns
        if self._first_input:
            pending = set(self.join.incomplete())
            waited = [s for s, t in self._first_input.items() if s in pending and t + self._partial_ns <= steady_ns]
            if waited:
                self.join.complete_partial(max(waited))  # the older ones go with it
            left = set(self.join.pending()) - set(waited)
            self._first_input = {s: t for s, t in self._first_input.items() if s in left}
        stamp = self._blind_frame()
        if stamp is not None and self._answered_at is not None and self._answered_at + self._blind_ns <= steady_ns:
            self._answer_blind(stamp)

    def deadline(self) -> int | None:
        """The steady ns at which `poll` has something to do, None while nothing waits."""
        incomplete = set(self.join.incomplete())  # a stamp ahead of the clock waits for the clock first
        due = [t + self._partial_ns for s, t in self._first_input.items() if s in incomplete]
        if self._answered_at is not None and self._blind_frame() is not None:
            due.append(self._answered_at + self._blind_ns)
        return min(due) if due else None

    def check_inputs(self, clock_ns: int) -> None:
        """With `input_timeout_s`: once no step has been answered for that long on the node's clock, publish the
        stage's safe state (`timed_out`), again at each call, until a step is answered."""
        timeout_s = self.stage.input_timeout_s
        since = self.since_ns if self.answered_ns is None else self.answered_ns
        if timeout_s <= 0.0 or since is None:
            return  # on sim time before the first /clock: no time has gone by
        age_s = (clock_ns - since) * 1e-9
        if age_s <= timeout_s:
            if self.timed_out:
                self.timed_out = False
                self.log.info("inputs again")
            return
        if not self.timed_out:
            self.timed_out = True
            self.log.warning(f"no inputs for {age_s:.2f} s (more than input_timeout_s = {timeout_s:g} s): "
                             "publishing the stage's safe state")
        for index, msg in self.stage.timed_out():
            self._publish(index, msg)

    def frame_age_s(self, stamp_ns: int) -> float:
        """Steady time from the clock's reaching `stamp_ns` to the event in hand (0 if it has not been seen: a stamp
        from the future, or a node on the system clock)."""
        reached = self._reached.get(stamp_ns)
        return 0.0 if reached is None else max(self._now_ns - reached, 0) * 1e-9

    # --- steps ------------------------------------------------------------------------------------------------
    def step(self, stamp_ns: int, msgs: Mapping[Hashable, Any], kind: str = WHOLE,
             steady_ns: int | None = None) -> None:
        """Step the stage on `msgs` (and the latched inputs) and publish its answer (`steady_ns`: for a step that
        was deferred, when it runs)."""
        if steady_ns is not None:
            self._now_ns = steady_ns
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
        self._first_input = {s: t for s, t in self._first_input.items() if s > stamp_ns}
        whole = len(msgs) == len(self.stage.inputs)
        self._partial = None if whole or msgs.keys() & self.stage.sufficient else dict(msgs)
        self.on_complete(stamp_ns, msgs, WHOLE if whole else PARTIAL)
        return True

    def _correct(self, key: Hashable, stamp_ns: int, value: Any) -> None:
        msgs = {**(self._partial or {}), key: value}
        whole = len(msgs) == len(self.stage.inputs)
        self._partial = None if whole or key in self.stage.sufficient else msgs
        self.step(stamp_ns, msgs, CORRECTED)

    def _blind_frame(self) -> int | None:
        """The frame a blind answer would be for: the newest the clock reached, if newer than the last stepped and
        than the last answered blind, and none of its inputs has come (then the partial wait decides)."""
        stamp, last = self._clock_ns, self.join.last_completed
        if (self._blind_ns <= 0 or stamp is None or last is None or stamp <= last
                or (self._blind_stamp is not None and stamp <= self._blind_stamp)):
            return None
        return None if stamp in self.join.incomplete() else stamp

    def _answer_blind(self, stamp_ns: int) -> None:
        self._blind_stamp = stamp_ns
        msgs = self.stage.blind(stamp_ns)
        if not msgs:
            return  # nothing to go on
        for index, msg in msgs:
            self._publish(index, msg)
        self._answered_at = self._now_ns
        last = self.join.last_completed or 0
        self.counts.blind += 1
        self.counts.longest_blind_s = max(self.counts.longest_blind_s, (stamp_ns - last) * 1e-9)
        self.trace.mark(stamp_ns, "blind")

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
            self._publish(index, msg)
        self._answered_at = self._now_ns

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
