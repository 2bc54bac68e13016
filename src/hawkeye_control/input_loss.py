"""When a controller answers a frame whose inputs come late, in part or not at all (real time over a radio): the
timing half of its input-loss policy; what it computes on what came is hawkeye_control.controller.ControlLoop's.

A hawkeye_common.stage_runner.FramePolicy: the stage runner calls it at each event, with every time given, and it
decides, on the runner's steady clock:
- partial (`partial_after_s` > 0): the frame's first input came that long ago, or an input of `sufficient` came (the
  reference, which carries the pose report): it is stepped with what came, the rest taken as lost on its way;
- corrected: an input of the last frame stepped partially comes after all, late rather than lost: the frame is
  stepped again with it (the controller takes its partial step back first);
- blind (`blind_after_s` > 0, sim time): nothing has been published for that long and the clock has reached a frame
  newer than the last stepped, of which nothing has come: `blind(stamp)`'s messages are published (no step is
  taken, and what comes of that frame later is stepped as usual);
- timed out (`input_timeout_s` > 0): once no step has been answered for that long on the node's clock, the safe
  state (`safe_state()`, a stop) is published, again at each watch, until a step is answered.
"""

from __future__ import annotations

from collections.abc import Callable, Hashable, Mapping, Sequence
from typing import Any

from hawkeye_common.stage_runner import CORRECTED, StageRunner

Messages = Sequence[tuple[int, Any]]  # (output index, message)


class InputLossPolicy:
    """The module docstring's policy, for a stage whose `blind(stamp_ns)` gives a frame's blind answer and whose
    `safe_state()` the messages of its safe state."""

    def __init__(self, partial_after_s: float, blind_after_s: float, sufficient: frozenset[Hashable],
                 input_timeout_s: float, blind: Callable[[int], Messages], safe_state: Callable[[], Messages]) -> None:
        self._partial_ns = round(partial_after_s * 1e9)
        self._blind_after_ns = round(blind_after_s * 1e9)
        self.sufficient = sufficient
        self.input_timeout_s = input_timeout_s
        # How often the runner's driver calls `watch`, on the node's clock (0: never).
        self.watch_period_s = input_timeout_s / 4 if input_timeout_s > 0.0 else 0.0
        self._blind, self._safe_state = blind, safe_state
        self.runner: StageRunner | None = None
        self._blind_ns = 0
        self.timed_out = False
        self._partial: dict[Hashable, Any] | None = None  # the last stamp's inputs, while it lacks some
        self._first_input: dict[int, int] = {}  # pending stamp -> steady ns when its first input came
        self._blind_stamp: int | None = None  # the last frame answered blind (or found with nothing to go on)

    def bind(self, runner: StageRunner) -> None:
        self.runner = runner
        self._blind_ns = self._blind_after_ns if runner.sim_time else 0

    # --- the runner's events ----------------------------------------------------------------------------------
    def late(self, key: Hashable, stamp_ns: int, value: Any) -> bool:
        """Whether `key`'s value is the rest of the last stamp, stepped in part: then it is stepped again with it."""
        runner = self.runner
        if self._partial is None or stamp_ns != runner.join.last_completed or key in self._partial:
            return False
        msgs = {**self._partial, key: value}
        whole = len(msgs) == len(runner.stage.inputs)
        self._partial = None if whole or key in self.sufficient else msgs
        runner.step(stamp_ns, msgs, CORRECTED)
        return True

    def arrived(self, key: Hashable, stamp_ns: int) -> None:
        """`key`'s input of `stamp_ns` joined the others: a sufficient one completes the stamp at once."""
        join = self.runner.join
        if self._partial_ns > 0 and stamp_ns in join.incomplete():
            if key in self.sufficient:
                join.complete_partial(stamp_ns)
            else:
                self._first_input.setdefault(stamp_ns, self.runner.now_ns)

    def completed(self, stamp_ns: int, msgs: Mapping[Hashable, Any]) -> None:
        """`stamp_ns` is to be stepped on `msgs`: what it lacks may come late."""
        self._first_input = {s: t for s, t in self._first_input.items() if s > stamp_ns}
        whole = len(msgs) == len(self.runner.stage.inputs)
        self._partial = None if whole or msgs.keys() & self.sufficient else dict(msgs)

    def poll(self) -> None:
        """Do what is due at the runner's now: the partial steps and the blind answer whose waits are over."""
        runner, now = self.runner, self.runner.now_ns
        if self._first_input:
            pending = set(runner.join.incomplete())
            waited = [s for s, t in self._first_input.items() if s in pending and t + self._partial_ns <= now]
            if waited:
                runner.join.complete_partial(max(waited))  # the older ones go with it
            left = set(runner.join.pending()) - set(waited)
            self._first_input = {s: t for s, t in self._first_input.items() if s in left}
        stamp = self._blind_frame()
        if stamp is not None and runner.answered_at is not None and runner.answered_at + self._blind_ns <= now:
            self._answer_blind(stamp)

    def deadline(self) -> int | None:
        """The steady ns at which `poll` has something to do, None while nothing waits."""
        if not self._first_input and self._blind_ns <= 0:
            return None  # no partial wait pending and no blind answers (lockstep): nothing to look at
        runner = self.runner
        incomplete = set(runner.join.incomplete())  # a stamp ahead of the clock waits for the clock first
        due = [t + self._partial_ns for s, t in self._first_input.items() if s in incomplete]
        if runner.answered_at is not None and self._blind_frame() is not None:
            due.append(runner.answered_at + self._blind_ns)
        return min(due) if due else None

    def watch(self, clock_ns: int) -> None:
        """The input timeout on the node's clock: publish the safe state while no step has been answered for
        input_timeout_s."""
        runner, timeout_s = self.runner, self.input_timeout_s
        since = runner.since_ns if runner.answered_ns is None else runner.answered_ns
        if timeout_s <= 0.0 or since is None:
            return  # on sim time before the first /clock: no time has gone by
        age_s = (clock_ns - since) * 1e-9
        if age_s <= timeout_s:
            if self.timed_out:
                self.timed_out = False
                runner.log.info("inputs again")
            return
        if not self.timed_out:
            self.timed_out = True
            runner.log.warning(f"no inputs for {age_s:.2f} s (more than input_timeout_s = {timeout_s:g} s): "
                               "publishing the stage's safe state")
        for index, msg in self._safe_state():
            runner.publish(index, msg)

    # --- blind answers ----------------------------------------------------------------------------------------
    def _blind_frame(self) -> int | None:
        """The frame a blind answer would be for: the newest the clock reached, if newer than the last stepped and
        than the last answered blind, and none of its inputs has come (then the partial wait decides)."""
        runner = self.runner
        stamp, last = runner.clock_ns, runner.join.last_completed
        if (self._blind_ns <= 0 or stamp is None or last is None or stamp <= last
                or (self._blind_stamp is not None and stamp <= self._blind_stamp)):
            return None
        return None if stamp in runner.join.incomplete() else stamp

    def _answer_blind(self, stamp_ns: int) -> None:
        runner = self.runner
        self._blind_stamp = stamp_ns
        msgs = self._blind(stamp_ns)
        if not msgs:
            return  # nothing to go on
        for index, msg in msgs:
            runner.publish(index, msg)
        runner.answered_at = runner.now_ns
        last = runner.join.last_completed or 0
        runner.counts.blind += 1
        runner.counts.longest_blind_s = max(runner.counts.longest_blind_s, (stamp_ns - last) * 1e-9)
        runner.trace.mark(stamp_ns, "blind")
