"""Unit tests for hawkeye_common.lockstep.StampJoin (join of inputs by stamp, re-send handling)."""

from __future__ import annotations

import itertools
from typing import Any

import pytest

from hawkeye_common.lockstep import AHEAD_OF_CLOCK, OLD_STAMP, StampJoin

KEYS = ("uav", 0, 1)


class Recorder:
    """A StampJoin on KEYS that records its callbacks."""

    def __init__(self, history: int = 8, with_repeat: bool = True) -> None:
        self.completed: list[tuple[int, dict[Any, Any]]] = []
        self.repeats: list[int] = []
        self.join = StampJoin(KEYS, lambda s, d: self.completed.append((s, dict(d))),
                              self.repeats.append if with_repeat else None, history=history)

    def send_all(self, stamp: int, order: tuple[Any, ...] = KEYS, tag: str = "") -> None:
        for key in order:
            self.join.add(key, stamp, f"{key}@{stamp}{tag}")


@pytest.mark.parametrize("order", list(itertools.permutations(KEYS)))
def test_completes_once_when_all_keys_arrive_in_any_order(order: tuple[Any, ...]) -> None:
    rec = Recorder()
    for key in order:
        assert rec.completed == []  # not before the last key
        rec.join.add(key, 100, f"{key}@100")
    assert rec.completed == [(100, {k: f"{k}@100" for k in KEYS})]
    assert rec.join.last_completed == 100
    assert rec.repeats == []


def test_successive_stamps_complete_once_each() -> None:
    rec = Recorder()
    for stamp in (50, 100, 150):
        rec.send_all(stamp, order=tuple(reversed(KEYS)))
    assert [s for s, _ in rec.completed] == [50, 100, 150]
    assert rec.repeats == []


def test_duplicate_key_does_not_complete_a_stamp() -> None:
    rec = Recorder()
    rec.join.add("uav", 100, "a")
    rec.join.add("uav", 100, "b")
    rec.join.add(0, 100, "c")
    rec.join.add(0, 100, "d")
    assert rec.completed == []
    rec.join.add(1, 100, "e")
    assert len(rec.completed) == 1 and rec.completed[0][0] == 100


def test_repeat_called_once_per_further_complete_round() -> None:
    rec = Recorder()
    rec.send_all(100)
    rec.join.add("uav", 100, "x")
    rec.join.add(0, 100, "x")
    assert rec.repeats == []  # a partial re-send is not a round
    rec.join.add(1, 100, "x")
    assert rec.repeats == [100]
    rec.send_all(100, order=(1, "uav", 0), tag="again")
    assert rec.repeats == [100, 100]
    assert len(rec.completed) == 1  # never computed twice


def test_repeat_counts_rounds_not_messages() -> None:
    rec = Recorder()
    rec.send_all(100)
    for _ in range(3):  # one key re-sent three times: still no complete round
        rec.join.add("uav", 100, "x")
    assert rec.repeats == []
    rec.join.add(0, 100, "x")
    rec.join.add(1, 100, "x")
    assert rec.repeats == [100]  # rounds = min over keys = 2
    rec.join.add(0, 100, "x")
    rec.join.add(1, 100, "x")
    assert rec.repeats == [100, 100]  # uav already had its third message: round 3 is complete


def test_repeat_rounds_restart_with_a_new_stamp() -> None:
    rec = Recorder()
    rec.send_all(100)
    rec.join.add("uav", 100, "x")  # half a re-send of 100
    rec.send_all(200)
    rec.join.add(0, 200, "x")
    rec.join.add(1, 200, "x")
    assert rec.repeats == []  # the uav re-send belonged to 100, not 200
    rec.join.add("uav", 200, "x")
    assert rec.repeats == [200]


def test_repeat_without_callback_is_harmless() -> None:
    rec = Recorder(with_repeat=False)
    rec.send_all(100)
    rec.send_all(100)
    assert len(rec.completed) == 1


def test_stamps_older_than_last_completed_are_refused() -> None:
    rec = Recorder()
    assert [rec.join.add(key, 200, "x") for key in KEYS] == [None] * len(KEYS)
    assert [rec.join.add(key, 100, "x") for key in KEYS] == [OLD_STAMP] * len(KEYS)
    assert [s for s, _ in rec.completed] == [200]
    assert rec.repeats == []
    assert rec.join.last_completed == 200


def test_completion_discards_older_pending_but_keeps_newer() -> None:
    rec = Recorder()
    rec.join.add("uav", 150, "old")
    rec.join.add("uav", 300, "new")
    rec.send_all(200)
    rec.join.add(0, 150, "late")
    rec.join.add(1, 150, "late")
    assert [s for s, _ in rec.completed] == [200]  # 150 was superseded by 200
    rec.join.add(0, 300, "x")
    rec.join.add(1, 300, "x")
    assert [s for s, _ in rec.completed] == [200, 300]
    assert rec.completed[1][1]["uav"] == "new"  # the value held while 200 completed


def test_pending_history_is_bounded() -> None:
    history = 3
    rec = Recorder(history=history)
    for stamp in range(1, 11):
        rec.join.add("uav", stamp, "x")
    assert len(rec.join._pending) <= history
    assert rec.join.evicted == 10 - history
    # The oldest incomplete stamps were forgotten: completing them is no longer possible ...
    rec.join.add(0, 1, "x")
    rec.join.add(1, 1, "x")
    assert rec.completed == []
    # ... while one of the kept ones still completes with the value it held.
    rec.join.add(0, 9, "y")
    rec.join.add(1, 9, "y")
    assert rec.completed == [(9, {"uav": "x", 0: "y", 1: "y"})]


def test_unknown_key_raises_and_changes_nothing() -> None:
    rec = Recorder()
    rec.join.add("uav", 100, "x")
    with pytest.raises(KeyError, match="2"):
        rec.join.add(2, 100, "x")
    rec.join.add(0, 100, "x")
    rec.join.add(1, 100, "x")
    assert [s for s, _ in rec.completed] == [100]
    with pytest.raises(KeyError):
        rec.join.add("usv_1", 100, "x")  # also for a completed stamp
    assert rec.repeats == []


def test_a_refused_stamp_stays_pending_until_retry_succeeds() -> None:
    ready = {"info": False}
    calls: list[int] = []

    def on_complete(stamp: int, _msgs: dict) -> bool:
        calls.append(stamp)
        return ready["info"]

    join = StampJoin(KEYS, on_complete)
    for stamp in (10, 20):
        for key in KEYS:
            join.add(key, stamp, key)
    assert calls == [10, 20] and join.last_completed is None
    join.retry()  # still refused: nothing changes
    assert calls == [10, 20, 20] and join.last_completed is None
    ready["info"] = True
    join.retry()  # the newest complete stamp is taken, and the older one with it
    assert calls == [10, 20, 20, 20] and join.last_completed == 20
    join.retry()  # nothing pending any more
    assert calls == [10, 20, 20, 20]


def test_stamps_too_far_ahead_of_the_clock_are_refused_and_change_nothing() -> None:
    completed: list[int] = []
    join = StampJoin(KEYS, lambda s, d: completed.append(s), lead_ns=100)
    # A complete set from a clock far ahead (the wall clock, against sim time) would end every later step.
    assert [join.add(key, 10**18, "x", now_ns=1000) for key in KEYS] == [AHEAD_OF_CLOCK] * len(KEYS)
    assert [join.add(key, 1100, "x", now_ns=1000) for key in KEYS] == [None] * len(KEYS)  # at the window's edge
    assert join.add("uav", 1101, "x") == AHEAD_OF_CLOCK  # against the clock as last given
    assert completed == [1100]


def test_a_held_join_completes_a_stamp_only_once_the_clock_has_reached_it() -> None:
    completed: list[int] = []
    join = StampJoin(KEYS, lambda s, d: completed.append(s), lead_ns=10_000, hold=True)
    for key in KEYS:
        join.add(key, 150, "early", now_ns=100)
    assert completed == [] and join.held == [150]
    join.advance(120)
    assert completed == [] and join.held == [150]
    for key in KEYS:  # the step before it still completes: the held one did not end it
        join.add(key, 120, "x", now_ns=120)
    assert completed == [120] and join.held == [150]
    join.advance(150)  # the clock got there after the inputs
    assert completed == [120, 150] and join.held == []
    for key in KEYS:
        join.add(key, 200, "x", now_ns=200)  # inputs after their clock: at once
    assert completed == [120, 150, 200]


def test_before_its_clock_is_given_a_held_join_takes_a_later_step_once_the_clock_gets_there() -> None:
    """A node restarted in the middle of a run: the re-sent step's inputs may come before its first /clock."""
    completed: list[int] = []
    join = StampJoin(KEYS, lambda s, d: completed.append(s), lead_ns=100, hold=True)
    for key in KEYS:  # no lead check without a clock, but held: the clock stands at 0
        assert join.add(key, 10**10, "x") is None
    assert completed == [] and join.held == [10**10]
    join.advance(10**10)
    assert completed == [10**10]
    first = StampJoin(KEYS, lambda s, d: completed.append(s), lead_ns=100, hold=True)
    for key in KEYS:  # the run's first step, stamped 0, before the first /clock
        first.add(key, 0, "x")
    assert completed == [10**10, 0]


def test_what_comes_ahead_of_the_clock_cannot_push_out_the_step_in_hand() -> None:
    completed: list[tuple[int, dict]] = []
    join = StampJoin(KEYS, lambda s, d: completed.append((s, dict(d))), history=3, lead_ns=10**9, hold=True)
    join.add("uav", 1000, "real", now_ns=1000)
    for stamp in range(1001, 1100):  # a flood of single messages stamped ahead
        join.add(0, stamp, "stray", now_ns=1000)
    join.add(0, 1000, "real")
    join.add(1, 1000, "real")
    assert completed == [(1000, {"uav": "real", 0: "real", 1: "real"})]
    assert join.evicted == 99 - 2


def test_a_stamp_completed_without_an_input_takes_what_it_has_and_ends_the_older_ones() -> None:
    rec = Recorder()
    rec.join.add("uav", 100, "uav@100")
    rec.join.add("uav", 200, "uav@200")
    rec.join.add(0, 200, "0@200")
    assert rec.join.incomplete() == [100, 200]
    rec.join.complete_partial(200)
    assert rec.completed == [(200, {"uav": "uav@200", 0: "0@200"})]
    assert rec.join.incomplete() == [] and rec.join.last_completed == 200
    assert rec.join.add(1, 200, "1@200") is None and rec.repeats == []  # the late input: no second answer
    assert rec.join.add(1, 100, "1@100") == OLD_STAMP
    with pytest.raises(ValueError, match="not newer"):
        rec.join.complete_partial(200)
    rec.join.complete_partial(300)  # of which nothing came
    assert rec.completed[-1] == (300, {}) and rec.join.last_completed == 300
    held = StampJoin(KEYS, lambda s, d: None, hold=True)
    held.add("uav", 500, "x", now_ns=400)
    assert held.incomplete() == []  # not due: the clock has not reached it
