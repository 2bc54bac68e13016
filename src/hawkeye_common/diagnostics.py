"""The graph's reports on /diagnostics (diagnostic_msgs/DiagnosticArray): their names, and building and reading the
two that tools rely on. Every node reports its published messages per topic when it stops (a bag can so be checked
against what was really published); the sim reports the end of the run."""

from __future__ import annotations

from collections.abc import Iterable, Mapping

from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus, KeyValue

from hawkeye_common.conversions import to_stamp

HARDWARE_ID = "hawkeye"
# DiagnosticStatus.name of a node's final report: "<node fqn>: published messages", one KeyValue per topic.
PUBLISHED_SUFFIX = ": published messages"
# DiagnosticStatus.name of a node's count of the messages it refused: "<node fqn>: refused inputs", one KeyValue per
# topic and reason ("<topic>: <reason>"), WARN once it has refused any.
REFUSED_SUFFIX = ": refused inputs"
# DiagnosticStatus.name of the sim's end-of-run report (steps, sim_time_s, stale_commands, ...), stamped with the
# last step's time.
RUN_COMPLETE = "sim: run complete"


def published_report(node: str, counts: Mapping[str, int], stamp_ns: int) -> DiagnosticArray:
    """`node`'s final report of the messages it published per topic."""
    status = DiagnosticStatus(level=DiagnosticStatus.OK, name=node + PUBLISHED_SUFFIX,
                              message=f"{sum(counts.values())} messages", hardware_id=HARDWARE_ID,
                              values=[KeyValue(key=t, value=str(n)) for t, n in sorted(counts.items())])
    report = DiagnosticArray(status=[status])
    report.header.stamp = to_stamp(stamp_ns)
    return report


def published_per_node(reports: Iterable[DiagnosticStatus]) -> dict[str, dict[str, int]]:
    """Per node (fully qualified name), the messages it published per topic (its last final report)."""
    return {status.name.removesuffix(PUBLISHED_SUFFIX): {kv.key: int(kv.value) for kv in status.values}
            for status in reports if status.name.endswith(PUBLISHED_SUFFIX)}


def published_total(per_node: Mapping[str, Mapping[str, int]]) -> dict[str, int]:
    """Messages published per topic, summed over the nodes (published_per_node)."""
    total: dict[str, int] = {}
    for counts in per_node.values():
        for topic, n in counts.items():
            total[topic] = total.get(topic, 0) + n
    return total


def refused_report(node: str, counts: Mapping[tuple[str, str], int], stamp_ns: int) -> DiagnosticArray:
    """`node`'s count of the messages it refused, per (topic, reason)."""
    total = sum(counts.values())
    status = DiagnosticStatus(level=DiagnosticStatus.WARN if total else DiagnosticStatus.OK,
                              name=node + REFUSED_SUFFIX, message=f"{total} messages refused", hardware_id=HARDWARE_ID,
                              values=[KeyValue(key=f"{topic}: {reason}", value=str(n))
                                      for (topic, reason), n in sorted(counts.items())])
    report = DiagnosticArray(status=[status])
    report.header.stamp = to_stamp(stamp_ns)
    return report


def refused_counts(reports: Iterable[DiagnosticStatus]) -> dict[str, dict[str, int]]:
    """Per node, its refused messages per "<topic>: <reason>" (each node's last report)."""
    return {status.name.removesuffix(REFUSED_SUFFIX): {kv.key: int(kv.value) for kv in status.values}
            for status in reports if status.name.endswith(REFUSED_SUFFIX)}


def run_complete_report(stamp_ns: int, values: Mapping[str, object]) -> DiagnosticArray:
    """The sim's end-of-run report, stamped with the last step's time."""
    status = DiagnosticStatus(level=DiagnosticStatus.OK, name=RUN_COMPLETE, hardware_id=HARDWARE_ID, message="done",
                              values=[KeyValue(key=k, value=str(v)) for k, v in values.items()])
    report = DiagnosticArray(status=[status])
    report.header.stamp = to_stamp(stamp_ns)
    return report


def run_complete_values(report: DiagnosticArray) -> tuple[int, dict[str, str]] | None:
    """(stamp ns, values) of a /diagnostics message that holds the sim's end-of-run report, else None."""
    for status in report.status:
        if status.name == RUN_COMPLETE:
            stamp = report.header.stamp
            return int(stamp.sec) * 1_000_000_000 + int(stamp.nanosec), {kv.key: kv.value for kv in status.values}
    return None
