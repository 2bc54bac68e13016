"""The stage runner (hawkeye_common.stage_runner) on a toy stage, every time given: when it steps a stamp whole, in
part, again with what came late, or answers a frame blind; what it refuses; its input timeout."""

from __future__ import annotations

from collections.abc import Hashable, Mapping
from typing import Any

import numpy as np
from geometry_msgs.msg import PoseStamped, Twist

from hawkeye_common import conversions as cv
from hawkeye_common.lockstep import AHEAD_OF_CLOCK, OLD_STAMP
from hawkeye_common.stage import Answer, Port, Stage
from hawkeye_common.stage_runner import MALFORMED, REFUSED_BY_STAGE, STEP_REFUSED, StageRunner
from hawkeye_common.throttled_log import ThrottledLogger

MS = 1_000_000
STEP = 50 * MS


class _Toy(Stage):
    """Inputs "a" and "b" (PoseStamped, read as their x); answers the sum of what came and how many came. "b" is
    sufficient when `b_suffices`. Refuses a step whose inputs sum to a negative number."""

    name = "toy"

    def __init__(self, partial_after_s: float = 0.0, blind_after_s: float = 0.0, b_suffices: bool = False,
                 input_timeout_s: float = 0.0) -> None:
        super().__init__()
        self.inputs = {key: Port(key, PoseStamped, read=lambda m: float(m.pose.position.x)) for key in ("a", "b")}
        self.outputs = [Port("out", Twist)]
        self.partial_after_s, self.blind_after_s, self.input_timeout_s = partial_after_s, blind_after_s, input_timeout_s
        self.sufficient = frozenset({"b"}) if b_suffices else frozenset()
        self.steps: list[tuple[int, dict]] = []
        self.blinds: list[int] = []

    def step(self, stamp_ns: int, msgs: Mapping[Hashable, Any]) -> Answer | None:
        self.steps.append((stamp_ns, dict(msgs)))
        if sum(msgs.values()) < 0:
            return None
        out = Twist()
        out.linear.x, out.linear.y = float(sum(msgs.values())), float(len(msgs))
        return Answer([out])

    def blind(self, stamp_ns: int) -> list[tuple[int, Any]]:
        self.blinds.append(stamp_ns)
        out = Twist()
        out.angular.z = float(stamp_ns)
        return [(0, out)]

    def timed_out(self) -> list[tuple[int, Any]]:
        return [(0, Twist())]


class _Run:
    def __init__(self, stage: _Toy, sim_time: bool = True) -> None:
        self.stage = stage
        self.out: list[Twist] = []
        self.refused: list[tuple[str, str]] = []
        self.runner = StageRunner(stage, lambda i, m: self.out.append(m), lambda t, r, d: self.refused.append((t, r)),
                                  {"a": "/a", "b": "/b"}, ThrottledLogger(_Quiet()), lead_ns=500 * MS,
                                  sim_time=sim_time)

    def send(self, key: str, stamp_ns: int, x: float, steady_ns: int) -> None:
        msg = cv.pose_stamped(stamp_ns, np.array([x, 0.0, 0.0]))
        self.runner.take(key, msg, self.runner.join._now_ns, steady_ns)

    def clock(self, stamp_ns: int, steady_ns: int) -> None:
        self.runner.clock(stamp_ns, steady_ns)


class _Quiet:
    def info(self, *args: Any, **kwargs: Any) -> None:
        pass

    def warning(self, *args: Any, **kwargs: Any) -> None:
        pass


def test_a_stamp_is_stepped_once_every_input_has_come_and_the_clock_has_reached_it() -> None:
    r = _Run(_Toy())
    r.clock(0, 0)
    r.send("a", STEP, 1.0, 1 * MS)
    r.send("b", STEP, 2.0, 2 * MS)
    assert r.out == []  # held: the clock has not reached it
    r.clock(STEP, 3 * MS)
    assert [(m.linear.x, m.linear.y) for m in r.out] == [(3.0, 2.0)]
    assert r.runner.counts.whole == 1 and r.runner.deadline() is None
    r.send("a", STEP, 1.0, 4 * MS)
    r.send("b", STEP, 2.0, 4 * MS)  # a re-send: the answer again, not a second step
    assert len(r.out) == 2 and len(r.stage.steps) == 1


def test_a_stamp_in_part_is_stepped_after_the_wait_and_again_when_the_rest_comes_late() -> None:
    r = _Run(_Toy(partial_after_s=0.02))
    r.clock(STEP, 0)
    r.send("a", STEP, 1.0, 10 * MS)
    assert r.runner.deadline() == 30 * MS
    r.runner.poll(29 * MS)
    assert r.out == []
    r.runner.poll(30 * MS)
    assert [(m.linear.x, m.linear.y) for m in r.out] == [(1.0, 1.0)]
    r.send("b", STEP, 2.0, 40 * MS)  # late, not lost: the stamp again, with it
    assert [(m.linear.x, m.linear.y) for m in r.out] == [(1.0, 1.0), (3.0, 2.0)]
    assert r.stage.steps == [(STEP, {"a": 1.0}), (STEP, {"a": 1.0, "b": 2.0})]
    counts = r.runner.counts
    assert (counts.whole, counts.partial, counts.corrected) == (0, 1, 1)
    r.send("b", STEP, 2.0, 41 * MS)  # nothing new now: a repeat
    assert len(r.stage.steps) == 2 and r.refused == []


def test_a_sufficient_input_steps_at_once_and_what_it_covers_corrects_nothing() -> None:
    r = _Run(_Toy(partial_after_s=1.0, b_suffices=True))
    r.clock(STEP, 0)
    r.send("b", STEP, 2.0, 1 * MS)
    assert [(m.linear.x, m.linear.y) for m in r.out] == [(2.0, 1.0)]
    r.send("a", STEP, 1.0, 2 * MS)
    assert len(r.stage.steps) == 1


def test_what_is_older_than_what_the_stage_acted_on_is_refused() -> None:
    r = _Run(_Toy(partial_after_s=0.02))
    r.clock(2 * STEP, 0)
    r.send("a", 2 * STEP, 1.0, 1 * MS)
    r.runner.poll(21 * MS)  # stepped in part
    r.send("b", STEP, 5.0, 22 * MS)  # the frame before: older than what was acted on
    assert r.refused == [("/b", OLD_STAMP)]
    r.send("a", 20 * STEP, 1.0, 23 * MS)  # beyond the lead
    assert r.refused[-1] == ("/a", AHEAD_OF_CLOCK)
    r.runner.take("a", Twist(), 2 * STEP, 24 * MS)  # no header
    assert r.refused[-1] == ("/a", MALFORMED)
    r.send("b", 2 * STEP, -9.0, 25 * MS)  # a correction the stage refuses
    assert r.refused[-1] == (STEP_REFUSED, REFUSED_BY_STAGE)


def test_a_frame_of_which_nothing_came_is_answered_blind_once_nothing_was_sent_for_the_wait() -> None:
    r = _Run(_Toy(partial_after_s=0.02, blind_after_s=0.06))
    r.clock(STEP, 0)
    r.clock(2 * STEP, 1 * MS)
    assert r.runner.deadline() is None  # nothing stepped yet: nothing to go on
    r.send("a", 2 * STEP, 1.0, 2 * MS)
    r.send("b", 2 * STEP, 1.0, 3 * MS)
    r.clock(3 * STEP, 50 * MS)
    assert r.runner.deadline() == 63 * MS
    r.runner.poll(63 * MS)
    assert r.stage.blinds == [3 * STEP] and r.out[-1].angular.z == 3 * STEP
    assert r.runner.deadline() is None  # once per frame
    r.clock(4 * STEP, 100 * MS)
    r.send("a", 4 * STEP, 1.0, 101 * MS)  # some of it came: the partial wait decides
    assert r.runner.deadline() == 121 * MS
    r.runner.poll(123 * MS)
    assert r.stage.blinds == [3 * STEP] and r.stage.steps[-1] == (4 * STEP, {"a": 1.0})
    r.send("b", 3 * STEP, 1.0, 124 * MS)  # the frame answered blind, late: older than the one stepped
    assert r.refused == [("/b", OLD_STAMP)]
    counts = r.runner.counts
    assert (counts.frames, counts.whole, counts.partial, counts.blind) == (4, 1, 1, 1)
    assert counts.longest_blind_s == 0.05


def test_the_inputs_of_a_frame_answered_blind_are_stepped_when_they_come() -> None:
    r = _Run(_Toy(partial_after_s=0.02, blind_after_s=0.06))
    r.clock(STEP, 0)
    r.send("a", STEP, 1.0, 1 * MS)
    r.send("b", STEP, 1.0, 1 * MS)
    r.clock(2 * STEP, 50 * MS)
    r.runner.poll(61 * MS)
    assert r.stage.blinds == [2 * STEP]
    r.send("a", 2 * STEP, 2.0, 70 * MS)
    r.send("b", 2 * STEP, 2.0, 71 * MS)
    assert r.stage.steps[-1] == (2 * STEP, {"a": 2.0, "b": 2.0}) and r.runner.counts.whole == 2


def test_no_step_for_the_input_timeout_publishes_the_safe_state_until_one_comes() -> None:
    r = _Run(_Toy(input_timeout_s=0.5))
    r.runner.check_inputs(10 * STEP)
    assert r.out == []  # no clock yet: no time has gone by
    r.clock(20 * STEP, 0)
    r.runner.check_inputs(29 * STEP)
    assert r.out == [] and not r.runner.timed_out
    r.runner.check_inputs(31 * STEP)
    assert r.runner.timed_out and r.out == [Twist()]
    r.clock(32 * STEP, 1 * MS)
    r.send("a", 32 * STEP, 1.0, 2 * MS)
    r.send("b", 32 * STEP, 1.0, 2 * MS)
    r.runner.check_inputs(32 * STEP)
    assert not r.runner.timed_out and r.out[-1].linear.x == 2.0


def test_on_the_system_clock_nothing_is_held_and_nothing_is_blind() -> None:
    r = _Run(_Toy(blind_after_s=0.01), sim_time=False)
    r.runner.started(0)
    r.send("a", STEP, 1.0, 0)
    r.send("b", STEP, 1.0, 0)
    assert len(r.out) == 1 and r.runner.deadline() is None


def test_a_frame_is_counted_once_whether_its_clock_or_its_step_comes_first() -> None:
    r = _Run(_Toy())
    r.send("a", 0, 1.0, 0)  # stamp 0, the clock's start: no jump of the clock to wait for
    r.clock(STEP, 1 * MS)
    r.send("b", 0, 1.0, 2 * MS)
    r.send("a", STEP, 1.0, 3 * MS)
    r.send("b", STEP, 1.0, 3 * MS)
    assert r.runner.counts.whole == 2 and r.runner.counts.frames == 2
