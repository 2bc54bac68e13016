"""The ready announcement: what a node says, latched on /hawkeye/node_ready (diagnostic_msgs/DiagnosticStatus), once
it is built, and again whenever a match count changes until the sim has started: its publications and subscriptions
with their message types, and how many endpoints each has matched. The sim's start barrier reads them, so that the
first step waits until every message will reach every subscriber (the recorder included).

On the wire each item is a KeyValue: "pub:<topic>" and "sub:<topic>" with the message type as value,
"pub_matched:<topic>" and "sub_matched:<topic>" with the number of subscriptions (publishers) the node's publishers
(subscriptions) on that topic have matched, the least if it has several.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass

from diagnostic_msgs.msg import DiagnosticStatus, KeyValue

from hawkeye_common.diagnostics import HARDWARE_ID

PUB, SUB, PUB_MATCHED, SUB_MATCHED = "pub:", "sub:", "pub_matched:", "sub_matched:"


@dataclass(frozen=True)
class Announcement:
    """node: its fully qualified name; publications and subscriptions: topic -> "pkg/msg/Type"; subscribers_matched:
    published topic -> subscriptions matched; publishers_matched: subscribed topic -> publishers matched."""

    node: str
    publications: Mapping[str, str]
    subscriptions: Mapping[str, str]
    subscribers_matched: Mapping[str, int]
    publishers_matched: Mapping[str, int]

    def to_status(self) -> DiagnosticStatus:
        items = sorted([(PUB + t, v) for t, v in self.publications.items()]
                       + [(SUB + t, v) for t, v in self.subscriptions.items()]
                       + [(PUB_MATCHED + t, str(n)) for t, n in self.subscribers_matched.items()]
                       + [(SUB_MATCHED + t, str(n)) for t, n in self.publishers_matched.items()])
        return DiagnosticStatus(level=DiagnosticStatus.OK, name=self.node, message="ready", hardware_id=HARDWARE_ID,
                                values=[KeyValue(key=k, value=v) for k, v in items])

    @classmethod
    def from_status(cls, msg: DiagnosticStatus) -> Announcement:
        """The announcement a status carries; ValueError if a match count is not an integer. A topic without its
        count has matched nothing yet."""
        values = {kv.key: kv.value for kv in msg.values}

        def named(kind: str) -> dict[str, str]:
            return {k[len(kind):]: v for k, v in values.items() if k.startswith(kind)}

        pubs, subs = named(PUB), named(SUB)
        pub_counts, sub_counts = named(PUB_MATCHED), named(SUB_MATCHED)
        return cls(msg.name, pubs, subs, {t: int(pub_counts.get(t, "0")) for t in pubs},
                   {t: int(sub_counts.get(t, "0")) for t in subs})
