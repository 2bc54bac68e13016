"""The stage runner (hawkeye_common.stage_runner) on a toy stage, every time given: it steps a stamp once every input
has come and the clock has reached it, answers a re-sent stamp from its cache, counts each frame once and refuses
what it cannot use. With a policy (hawkeye_control.input_loss): test_input_loss.py."""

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
    """Inputs "a" and "b" (PoseStamped, read as their x); answers the sum of what came and how many came. Refuses a
    step whose inputs sum to a negative number. Blind, it answers its stamp in angular.z; its safe state is a zero
    Twist."""

    name = "toy"

    def __init__(self) -> None:
        super().__init__()
        self.inputs = {key: Port(key, PoseStamped, read=lambda m: float(m.pose.position.x)) for key in ("a", "b")}
        self.outputs = [Port("out", Twist)]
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


def test_a_frame_is_counted_once_whether_its_clock_or_its_step_comes_first() -> None:
    r = _Run(_Toy())
    r.send("a", 0, 1.0, 0)  # stamp 0, the clock's start: no jump of the clock to wait for
    r.clock(STEP, 1 * MS)
    r.send("b", 0, 1.0, 2 * MS)
    r.send("a", STEP, 1.0, 3 * MS)
    r.send("b", STEP, 1.0, 3 * MS)
    assert r.runner.counts.whole == 2 and r.runner.counts.frames == 2


def test_what_is_older_than_the_last_step_ahead_of_the_clock_unreadable_or_refused_by_the_stage_is_refused() -> None:
    r = _Run(_Toy())
    r.clock(2 * STEP, 0)
    r.send("a", 2 * STEP, 1.0, 1 * MS)
    r.send("b", 2 * STEP, 1.0, 1 * MS)
    r.send("b", STEP, 5.0, 2 * MS)  # the frame before the one stepped
    assert r.refused == [("/b", OLD_STAMP)]
    r.send("a", 20 * STEP, 1.0, 3 * MS)  # beyond the lead
    assert r.refused[-1] == ("/a", AHEAD_OF_CLOCK)
    r.runner.take("a", Twist(), 2 * STEP, 4 * MS)  # no header
    assert r.refused[-1] == ("/a", MALFORMED)
    r.clock(3 * STEP, 5 * MS)
    r.send("a", 3 * STEP, -5.0, 6 * MS)
    r.send("b", 3 * STEP, 1.0, 6 * MS)  # a step the stage refuses: nothing published
    assert r.refused[-1] == (STEP_REFUSED, REFUSED_BY_STAGE) and len(r.out) == 1
    assert len(r.stage.steps) == 2 and r.runner.counts.whole == 1
