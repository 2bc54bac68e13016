"""`hawkeye bag reindex`: a bag whose recording was killed made whole again, as `ros2 bag reindex` does."""

from __future__ import annotations

import sys
from pathlib import Path

from mcap.records import Attachment, Channel, Message, Schema

from hawkeye_bag.messages import MessageDefinitionError
from hawkeye_bag.writer import SCENARIO_KEY
from hawkeye_tools.bag_info import BagError, bag_mcap_file, read_info, read_summary, readable_records


def reindex(bag_dir: Path) -> tuple[Path, int, Path | None]:
    """Make a bag whose recording was killed (no MCAP summary, no metadata.yaml, a torn last chunk) whole again, as
    `ros2 bag reindex` does: every message of its completed chunks, its topics with their QoS, and the scenario it
    keeps, written again into a finished MCAP file with its metadata.yaml. The original file is kept beside it as
    `<file>.torn`. Returns (the new file, messages written, the kept original; None for a bag that was whole,
    which is left alone)."""
    from hawkeye_bag.writer import BagWriter

    path = bag_mcap_file(bag_dir)
    with open(path, "rb") as f:
        finished = read_summary(f)[1] is not None
    if finished and (path.parent / "metadata.yaml").is_file():
        return path, read_info(bag_dir).message_count, None
    staging = path.parent / ".reindex" / path.parent.name  # the same name, so the same file name inside
    if staging.parent.exists():
        raise BagError(f"'{staging.parent}' is in the way: a reindex that did not finish? Remove it and try again")
    schemas: dict[int, str] = {}
    written = 0
    with BagWriter(staging) as bag:
        topics: dict[int, str] = {}
        for record in readable_records(path):
            if isinstance(record, Schema):
                schemas[record.id] = record.name
            elif isinstance(record, Channel):
                try:
                    bag.add_topic(record.topic, schemas[record.schema_id],
                                  record.metadata.get("offered_qos_profiles", ""))
                except (KeyError, ValueError, MessageDefinitionError) as exc:
                    print(f"hawkeye bag: reindex leaves out '{record.topic}': {exc}", file=sys.stderr)
                    continue
                topics[record.id] = record.topic
            elif isinstance(record, Message) and record.channel_id in topics:
                bag.write(topics[record.channel_id], record.data, record.log_time, record.publish_time,
                          record.sequence)
                written += 1
            elif isinstance(record, Attachment) and record.media_type == "application/yaml":  # keep_scenario's
                bag.attach(record.name, record.data, record.media_type, record.log_time)
                bag.set_custom_data(SCENARIO_KEY, record.name)
    kept = path.with_name(path.name + ".torn")
    path.rename(kept)
    new = path.parent / bag.file_name
    (staging / bag.file_name).rename(new)
    (staging / "metadata.yaml").replace(path.parent / "metadata.yaml")
    staging.rmdir()
    staging.parent.rmdir()
    return new, written, kept
