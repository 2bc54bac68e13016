"""Joining inputs by stamp, for nodes in a lockstep (or real-time) pipeline.

Each pipeline node waits for one message per input key with the same stamp, computes once, and caches what it
published. The sim re-sends a step whose answers do not arrive (DDS may drop a publisher's first messages right
after discovery); a node that sees the complete input set of a stamp again re-publishes its cached output instead of
computing twice, so re-sends are harmless and results do not depend on timing.
"""

from __future__ import annotations

from collections.abc import Callable, Hashable, Iterable
from typing import Any


class StampJoin:
    """Collect one value per key per stamp (ns) and call `on_complete(stamp, {key: value})` once per stamp, or
    `on_repeat(stamp)` each further time a complete set of that stamp arrives. An `on_complete` that returns False
    leaves the stamp pending, so that `retry()` or the next message of that stamp calls it again. Stamps older than
    the newest completed one are dropped; at most `history` incomplete stamps are kept."""

    def __init__(self, keys: Iterable[Hashable], on_complete: Callable[[int, dict[Hashable, Any]], None],
                 on_repeat: Callable[[int], None] | None = None, history: int = 8) -> None:
        self.keys = frozenset(keys)
        self._on_complete = on_complete
        self._on_repeat = on_repeat
        self._history = history
        self._pending: dict[int, dict[Hashable, Any]] = {}
        self._rounds: dict[Hashable, int] = {}
        self._done_stamp: int | None = None
        self._done_rounds = 0
        self.dropped = 0

    @property
    def last_completed(self) -> int | None:
        return self._done_stamp

    def add(self, key: Hashable, stamp_ns: int, value: Any) -> None:
        if key not in self.keys:
            raise KeyError(f"unknown input key {key!r}")
        if self._done_stamp is not None and stamp_ns <= self._done_stamp:
            if stamp_ns == self._done_stamp:
                self._count_repeat(key)
            else:
                self.dropped += 1
            return
        slot = self._pending.setdefault(stamp_ns, {})
        slot[key] = value
        if len(slot) == len(self.keys):
            self._complete(stamp_ns)
        elif len(self._pending) > self._history:
            del self._pending[min(self._pending)]
            self.dropped += 1

    def retry(self) -> None:
        """Call `on_complete` again for the newest complete stamp it left pending (it returned False), e.g. once
        the side input it waited for has arrived."""
        complete = [s for s, slot in self._pending.items() if len(slot) == len(self.keys)]
        if complete:
            self._complete(max(complete))

    def _complete(self, stamp_ns: int) -> None:
        if self._on_complete(stamp_ns, self._pending[stamp_ns]) is False:
            return  # not handled yet: keep the inputs; retry() or the next arrival of this stamp tries again
        for old in [s for s in self._pending if s <= stamp_ns]:
            del self._pending[old]
        self._done_stamp, self._done_rounds = stamp_ns, 1
        self._rounds = {k: 1 for k in self.keys}

    def _count_repeat(self, key: Hashable) -> None:
        self._rounds[key] = self._rounds.get(key, 0) + 1
        rounds = min(self._rounds.values())
        if rounds > self._done_rounds:
            self._done_rounds = rounds
            if self._on_repeat is not None:
                self._on_repeat(self._done_stamp)  # type: ignore[arg-type]


class OutputCache:
    """The messages a node published for its latest completed stamp, in order, so that a re-sent step is answered
    by publishing them again (`publish` fits StampJoin's `on_repeat`)."""

    def __init__(self, publishers: list) -> None:
        self.publishers = publishers
        self._msgs: list = []

    def set(self, msgs: list) -> None:
        """Cache one message per publisher (same order) and publish them."""
        if len(msgs) != len(self.publishers):
            raise ValueError(f"{len(msgs)} messages for {len(self.publishers)} publishers")
        self._msgs = list(msgs)
        self.publish()

    def publish(self, _stamp_ns: int | None = None) -> None:
        for pub, msg in zip(self.publishers, self._msgs):
            pub.publish(msg)
