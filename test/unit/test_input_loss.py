"""The controller's input-loss policy (hawkeye_control.input_loss) through the stage runner on a toy stage, every
time given: when a stamp is stepped in part, again with what came late, or answered blind; its input timeout."""

from __future__ import annotations

from geometry_msgs.msg import Twist

from hawkeye_common.lockstep import AHEAD_OF_CLOCK, OLD_STAMP
from hawkeye_common.stage_runner import MALFORMED, REFUSED_BY_STAGE, STEP_REFUSED
from hawkeye_control.input_loss import InputLossPolicy
from test_stage_runner import MS, STEP, _Run
from test_stage_runner import _Toy as _Plain


class _Toy(_Plain):
    """The plain toy under the policy; "b" suffices for a step when `b_suffices`."""

    def __init__(self, partial_after_s: float = 0.0, blind_after_s: float = 0.0, b_suffices: bool = False,
                 input_timeout_s: float = 0.0) -> None:
        super().__init__()
        self.policy = InputLossPolicy(partial_after_s, blind_after_s, frozenset({"b"}) if b_suffices else frozenset(),
                                      input_timeout_s, self.blind, self.timed_out)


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
    r.runner.watch(10 * STEP)
    assert r.out == []  # no clock yet: no time has gone by
    r.clock(20 * STEP, 0)
    r.runner.watch(29 * STEP)
    assert r.out == [] and not r.stage.policy.timed_out
    r.runner.watch(31 * STEP)
    assert r.stage.policy.timed_out and r.out == [Twist()]
    r.clock(32 * STEP, 1 * MS)
    r.send("a", 32 * STEP, 1.0, 2 * MS)
    r.send("b", 32 * STEP, 1.0, 2 * MS)
    r.runner.watch(32 * STEP)
    assert not r.stage.policy.timed_out and r.out[-1].linear.x == 2.0


def test_on_the_system_clock_nothing_is_held_and_nothing_is_blind() -> None:
    r = _Run(_Toy(blind_after_s=0.01), sim_time=False)
    r.runner.started(0)
    r.send("a", STEP, 1.0, 0)
    r.send("b", STEP, 1.0, 0)
    assert len(r.out) == 1 and r.runner.deadline() is None
