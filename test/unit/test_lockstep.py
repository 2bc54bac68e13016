"""Unit tests for hawkeye_common.lockstep.StampJoin (join of inputs by stamp, re-send handling)."""

from __future__ import annotations

import itertools
from typing import Any

import pytest

from hawkeye_common.lockstep import StampJoin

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


def test_stamps_older_than_last_completed_are_dropped() -> None:
    rec = Recorder()
    rec.send_all(200)
    assert rec.join.dropped == 0
    rec.send_all(100)
    assert [s for s, _ in rec.completed] == [200]
    assert rec.repeats == []
    assert rec.join.dropped == len(KEYS)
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
    assert rec.join.dropped == 10 - history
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
