"""Joining inputs by stamp, for nodes in a lockstep (or real-time) pipeline.

Each pipeline node waits for one message per input key with the same stamp, computes once, and caches what it
published. The sim re-sends a step whose answers do not arrive (DDS may drop a publisher's first messages right
after discovery); a node that sees the complete input set of a stamp again re-publishes its cached output instead of
computing twice, so re-sends are harmless and results do not depend on timing.
"""

from __future__ import annotations

from collections.abc import Callable, Hashable, Iterable
from typing import Any


# Why StampJoin.add refused a message (the reasons a node counts on /diagnostics).
OLD_STAMP = "stamp not newer than the last step taken"
AHEAD_OF_CLOCK = "stamp ahead of the node's clock"


class StampJoin:
    """Collect one value per key per stamp (ns) and call `on_complete(stamp, {key: value})` once per stamp, or
    `on_repeat(stamp)` each further time a complete set of that stamp arrives. An `on_complete` that returns False
    leaves the stamp pending, so that `retry()` or the next message of that stamp calls it again.

    What arrives is judged against the node's clock where `add` is given it (`now_ns`): a stamp more than `lead_ns`
    ahead of it is refused, and with `hold` a complete stamp still ahead of it waits until `advance` brings the
    clock there (sim time, which moves in steps: a stray message can then never complete a step the sim has not
    reached; until a clock is given, it stands at 0, as sim time does before its first /clock, and no stamp is
    too far ahead: a node started in the middle of a run takes the step in hand once its clock gets there). Stamps
    older than the newest completed one are refused too. At most `history` incomplete stamps are
    kept; beyond that the one farthest ahead of the clock goes first, else the oldest, so that what is sent ahead of
    time cannot push out the step in hand."""

    def __init__(self, keys: Iterable[Hashable], on_complete: Callable[[int, dict[Hashable, Any]], None],
                 on_repeat: Callable[[int], None] | None = None, history: int = 8, lead_ns: int | None = None,
                 hold: bool = False) -> None:
        self.keys = frozenset(keys)
        self._on_complete = on_complete
        self._on_repeat = on_repeat
        self._history = history
        self._lead_ns = lead_ns
        self._hold = hold
        self._now_ns: int | None = None
        self._pending: dict[int, dict[Hashable, Any]] = {}
        self._rounds: dict[Hashable, int] = {}
        self._done_stamp: int | None = None
        self._done_rounds = 0
        self.evicted = 0  # incomplete stamps given up for newer ones

    @property
    def last_completed(self) -> int | None:
        return self._done_stamp

    @property
    def held(self) -> list[int]:
        """The complete stamps that wait for the clock (`hold`)."""
        return sorted(s for s, slot in self._pending.items() if len(slot) == len(self.keys) and not self._due(s))

    def add(self, key: Hashable, stamp_ns: int, value: Any, now_ns: int | None = None) -> str | None:
        """Take `value` as input `key` of `stamp_ns`; None when taken (or counted as a re-send), else why not
        (OLD_STAMP, AHEAD_OF_CLOCK). KeyError for a key the join does not have."""
        if key not in self.keys:
            raise KeyError(f"unknown input key {key!r}")
        if now_ns is not None:
            self._now_ns = now_ns
        if self._done_stamp is not None and stamp_ns <= self._done_stamp:
            if stamp_ns < self._done_stamp:
                return OLD_STAMP
            self._count_repeat(key)
            return None
        if self._lead_ns is not None and self._now_ns is not None and stamp_ns > self._now_ns + self._lead_ns:
            return AHEAD_OF_CLOCK
        slot = self._pending.setdefault(stamp_ns, {})
        slot[key] = value
        if len(slot) == len(self.keys) and self._due(stamp_ns):
            self._complete(stamp_ns)
        elif len(self._pending) > self._history:
            self._evict()
        return None

    def pending(self) -> list[int]:
        """Every stamp that has some of its inputs or waits for the clock, oldest first."""
        return sorted(self._pending)

    def incomplete(self) -> list[int]:
        """The stamps that have some of their inputs and are due (not held for the clock), oldest first."""
        return sorted(s for s, slot in self._pending.items() if len(slot) < len(self.keys) and self._due(s))

    def complete_partial(self, stamp_ns: int) -> None:
        """Call `on_complete` for `stamp_ns` with the inputs it has, none if none came, as if it were complete (a
        stage that answers a frame whose inputs were lost on their way). ValueError for a stamp not newer than the
        last completed."""
        if self._done_stamp is not None and stamp_ns <= self._done_stamp:
            raise ValueError(f"stamp {stamp_ns} is not newer than the last completed, {self._done_stamp}")
        self._pending.setdefault(stamp_ns, {})
        self._complete(stamp_ns)

    def advance(self, now_ns: int) -> None:
        """The node's clock reached `now_ns`: complete the newest complete stamp that is no longer ahead of it."""
        self._now_ns = now_ns
        self.retry()

    def retry(self) -> None:
        """Call `on_complete` again for the newest complete stamp it left pending (it returned False), e.g. once
        the side input it waited for has arrived."""
        complete = [s for s, slot in self._pending.items() if len(slot) == len(self.keys) and self._due(s)]
        if complete:
            self._complete(max(complete))

    def _due(self, stamp_ns: int) -> bool:
        return not self._hold or stamp_ns <= (self._now_ns or 0)  # a clock not given yet stands at 0

    def _evict(self) -> None:
        ahead = [s for s in self._pending if self._now_ns is not None and s > self._now_ns]
        del self._pending[max(ahead) if ahead else min(self._pending)]
        self.evicted += 1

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

