"""A logger whose throttling is cheap. rclpy's own (`throttle_duration_sec`) finds its call site through `inspect`
on every call, source files and real paths included: 0.5-0.7 ms a call here, which a stream of bad messages turns
into a busy core."""

from __future__ import annotations

import sys
import time
from typing import Any


class ThrottledLogger:
    """Wraps an rclpy logger: `info` and `warning` with `throttle_duration_sec` log at most once per that many
    seconds (steady clock) per call site, the site told by its code object and line; without it, they log."""

    def __init__(self, logger: Any) -> None:
        self.logger = logger
        self._last: dict[tuple[Any, int], float] = {}

    def _due(self, period_s: float | None) -> bool:
        if not period_s:
            return True
        caller = sys._getframe(2)
        site = (caller.f_code, caller.f_lineno)
        now = time.monotonic()
        if now - self._last.get(site, -period_s) < period_s:
            return False
        self._last[site] = now
        return True

    def info(self, message: str, throttle_duration_sec: float | None = None, **kwargs: Any) -> Any:
        return self.logger.info(message, **kwargs) if self._due(throttle_duration_sec) else False

    def warning(self, message: str, throttle_duration_sec: float | None = None, **kwargs: Any) -> Any:
        return self.logger.warning(message, **kwargs) if self._due(throttle_duration_sec) else False
