"""Unit tests for hawkeye_common.throttled_log.ThrottledLogger."""

from __future__ import annotations

from hawkeye_common.throttled_log import ThrottledLogger


class _Lines:
    def __init__(self) -> None:
        self.lines: list[tuple[str, str]] = []

    def info(self, message: str) -> None:
        self.lines.append(("info", message))

    def warning(self, message: str) -> None:
        self.lines.append(("warning", message))


def test_each_call_site_is_throttled_on_its_own_and_unthrottled_calls_always_log() -> None:
    out = _Lines()
    log = ThrottledLogger(out)
    for k in range(3):
        log.warning(f"a {k}", throttle_duration_sec=3600.0)
        log.warning(f"b {k}", throttle_duration_sec=3600.0)
        log.info(f"c {k}")
    assert out.lines == [("warning", "a 0"), ("warning", "b 0"), ("info", "c 0"), ("info", "c 1"), ("info", "c 2")]


def test_a_site_logs_again_once_its_period_has_passed() -> None:
    out = _Lines()
    log = ThrottledLogger(out)
    for k in range(3):
        log.warning(f"x {k}", throttle_duration_sec=1e-9)
    assert [m for _, m in out.lines] == ["x 0", "x 1", "x 2"]
