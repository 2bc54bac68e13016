"""The sim's start barrier: the first step waits until every wanted node has announced itself
(hawkeye_common.readiness), each of its subscriptions shows in the graph, the recorder subscribes to every topic
those nodes and the sim publish, and every publisher and subscription among them has matched every endpoint at the
other end of its topic. DDS drops a sample whose reader has not matched the writer yet, and repairs it only seconds
later: so no node and no bag misses the first step."""

from __future__ import annotations

from collections.abc import Iterable

from diagnostic_msgs.msg import DiagnosticStatus

from hawkeye_common.node_main import HawkeyeNode, fully_qualified_name
from hawkeye_common.readiness import Announcement


class StartBarrier:
    """What still holds back `node`'s first step: the announcements of the nodes `wanted` (fully qualified names),
    the graph as `node` sees it, and optionally a `recorder` (fully qualified name) that must record everything, or
    only `recorded` topics (fully qualified names) if any are given."""

    def __init__(self, node: HawkeyeNode, wanted: Iterable[str], recorder: str | None = None,
                 recorded: Iterable[str] = ()) -> None:
        self.node = node
        self.wanted = {"/" + name.strip().lstrip("/") for name in wanted if name.strip()}
        self.recorder = "/" + recorder.lstrip("/") if recorder else None
        self.recorded = frozenset(recorded)
        self.announcements: dict[str, Announcement] = {}

    def take(self, msg: DiagnosticStatus) -> bool:
        """Note an announcement; False if it is malformed (and dropped)."""
        try:
            self.announcements[msg.name] = Announcement.from_status(msg)
        except ValueError:
            return False
        return True

    def _subscribers(self, topic: str) -> set[str]:
        return {fully_qualified_name(i.node_name, i.node_namespace)
                for i in self.node.get_subscriptions_info_by_topic(topic)}

    def pending(self) -> list[str]:
        """What still holds back the first step, as readable items (empty when stepping may start)."""
        node = self.node
        missing = sorted(self.wanted - self.announcements.keys())
        if missing:
            return [f"announcement of {name}" for name in missing]
        pending = []
        for name in sorted(self.wanted):
            for topic, n in sorted(self.announcements[name].publishers_matched.items()):
                if name not in self._subscribers(topic):
                    pending.append(f"{name} on {topic}")
                elif n < node.count_publishers(topic):
                    pending.append(f"{name} to match {node.count_publishers(topic)} publishers on {topic}")
        pending += [f"{node.fully_qualified_name} to match {node.count_publishers(s.topic_name)} publishers on "
                    f"{s.topic_name}" for s in node.subscriptions
                    if s.get_publisher_count() < node.count_publishers(s.topic_name)]
        # Publishers and the subscriptions each has matched; the sim's own counts are live.
        matched = {node.fully_qualified_name: {p.topic_name: p.get_subscription_count() for p in node.counted}}
        matched.update({name: dict(self.announcements[name].subscribers_matched) for name in self.wanted})
        for topic in sorted(set().union(*matched.values())):
            subscribers = self._subscribers(topic)
            if (self.recorder is not None and self.recorder not in subscribers
                    and (not self.recorded or topic in self.recorded)):
                pending.append(f"{self.recorder} on {topic}")
            pending += [f"{name} to match {len(subscribers)} subscriptions on {topic}"
                        for name, counts in matched.items() if counts.get(topic, len(subscribers)) < len(subscribers)]
        return pending
