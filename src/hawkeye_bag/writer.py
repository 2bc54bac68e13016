"""A rosbag2 bag writer with MCAP storage, without rosbag2: serialized CDR messages in, a bag `ros2 bag` can read out.

The bag is a directory holding ``<name>_0.mcap`` (MCAP profile "ros2", one ``ros2msg`` schema per message type,
one ``cdr`` channel per topic) and ``metadata.yaml`` in rosbag2's version-9 format, written on close.
"""

from __future__ import annotations

import threading
from collections.abc import Iterable, Mapping
from pathlib import Path
from types import TracebackType
from typing import Any

import yaml
from mcap.writer import LIBRARY_IDENTIFIER, CompressionType, Writer

from hawkeye_bag.messages import message_definition, message_type_hash, split_type_name

ROSBAG2_METADATA_VERSION = 9
BAG_INFORMATION = "rosbag2_bagfile_information"  # metadata.yaml's one top-level key
# custom_data key naming the attachment that holds the run's scenario params file (keep_scenario).
SCENARIO_KEY = "hawkeye.scenario"
ROS_DISTRO = "jazzy"
LIBRARY = f"hawkeye_bag; {LIBRARY_IDENTIFIER}"

_COMPRESSION = {"none": CompressionType.NONE, "lz4": CompressionType.LZ4, "zstd": CompressionType.ZSTD}


def offered_qos_yaml(profiles: Iterable[Mapping[str, Any]]) -> str:
    """rosbag2's serialized `offered_qos_profiles` string: a YAML sequence of QoS mappings ("[]" for none).

    Each mapping holds history, depth, reliability, durability, deadline, lifespan, liveliness,
    liveliness_lease_duration, avoid_ros_namespace_conventions; durations as {sec, nsec}, policies as
    rosbag2 v9 strings ("keep_last", "reliable", "volatile", "automatic", ...)."""
    items = [dict(p) for p in profiles]
    if not items:
        return "[]"
    return yaml.safe_dump(items, default_flow_style=False, sort_keys=False)


def _parse_qos(topic: str, qos_profiles: str) -> list[Any]:
    if not qos_profiles.strip():
        return []
    try:
        parsed = yaml.safe_load(qos_profiles)
    except yaml.YAMLError as exc:
        raise ValueError(f"offered QoS profiles of topic '{topic}' are not valid YAML: {exc}") from None
    if not isinstance(parsed, list):
        raise ValueError(
            f"offered QoS profiles of topic '{topic}' must be a YAML sequence, got {type(parsed).__name__}"
        )
    return parsed


class BagWriter:
    """Writes one rosbag2 bag directory (MCAP storage) from already serialized CDR messages.

    Not a ROS node: callers hand in bytes and nanosecond timestamps. Thread-safe. Use as a context manager or
    call close(); metadata.yaml exists only after close.
    """

    def __init__(self, directory: Path | str, compression: str = "none", chunk_size: int = 4 * 1024 * 1024) -> None:
        if compression not in _COMPRESSION:
            raise ValueError(f"compression must be one of {sorted(_COMPRESSION)}, got {compression!r}")
        if not isinstance(chunk_size, int) or chunk_size <= 0:
            raise ValueError(f"chunk_size must be a positive number of bytes, got {chunk_size!r}")
        self.directory = Path(directory)
        if self.directory.exists():
            if not self.directory.is_dir():
                raise FileExistsError(f"bag path '{self.directory}' exists and is not a directory")
            if any(self.directory.iterdir()):
                raise FileExistsError(
                    f"bag directory '{self.directory}' already exists and is not empty; refusing to overwrite"
                )
        self.directory.mkdir(parents=True, exist_ok=True)
        self.file_name = f"{self.directory.name}_0.mcap"
        self.path = self.directory / self.file_name
        self._lock = threading.Lock()
        self._stream = open(self.path, "xb")  # noqa: SIM115 - closed in close()
        self._writer = Writer(self._stream, chunk_size=chunk_size, compression=_COMPRESSION[compression])
        self._writer.start(profile="ros2", library=LIBRARY)
        self._schemas: dict[str, int] = {}
        self._hashes: dict[str, str] = {}  # type -> RIHS01 type description hash
        self._channels: dict[str, int] = {}
        self._topics: dict[str, dict[str, Any]] = {}
        self._counts: dict[str, int] = {}
        self._t_min: int | None = None
        self._t_max: int | None = None
        self._custom_data: dict[str, str] = {}
        self._closed = False

    @staticmethod
    def _ros2_type(type_name: str) -> str:
        pkg, name = split_type_name(type_name)
        return f"{pkg}/msg/{name}"

    def add_topic(self, name: str, type_name: str, qos_profiles: str = "") -> int:
        """Register topic `name` of message type `type_name` ("pkg/msg/Type"); returns its MCAP channel id.

        The type's ros2msg schema is stored once per type; `qos_profiles` is rosbag2's serialized offered-QoS
        YAML (see offered_qos_yaml). Registering the same topic and type again returns the existing channel."""
        if not name.startswith("/"):
            raise ValueError(f"topic name must be fully qualified (start with '/'), got {name!r}")
        ros_type = self._ros2_type(type_name)
        offered = _parse_qos(name, qos_profiles)
        with self._lock:
            self._check_open()
            if name in self._topics:
                if self._topics[name]["type"] != ros_type:
                    raise ValueError(
                        f"topic '{name}' is already registered with type {self._topics[name]['type']}, not {ros_type}"
                    )
                return self._channels[name]
            if ros_type not in self._schemas:
                definition, type_hash = message_definition(ros_type), message_type_hash(ros_type)
                self._schemas[ros_type] = self._writer.register_schema(
                    name=ros_type, encoding="ros2msg", data=definition.encode("utf-8")
                )
                self._hashes[ros_type] = type_hash
            self._channels[name] = self._writer.register_channel(
                topic=name,
                message_encoding="cdr",
                schema_id=self._schemas[ros_type],
                metadata={"offered_qos_profiles": qos_profiles if offered else "[]",
                          "topic_type_hash": self._hashes[ros_type]},
            )
            self._topics[name] = {
                "name": name,
                "type": ros_type,
                "serialization_format": "cdr",
                "offered_qos_profiles": offered,
                "type_description_hash": self._hashes[ros_type],
            }
            self._counts[name] = 0
            return self._channels[name]

    def write(self, topic: str, data: bytes, log_time_ns: int, publish_time_ns: int, sequence: int = 0) -> None:
        """Append one serialized message; log_time_ns is the receive time, publish_time_ns the send time (ns)."""
        if log_time_ns < 0 or publish_time_ns < 0:
            raise ValueError(f"timestamps must be >= 0 ns, got log {log_time_ns} and publish {publish_time_ns}")
        with self._lock:
            self._check_open()
            channel = self._channels.get(topic)
            if channel is None:
                raise KeyError(f"topic '{topic}' was not registered with add_topic")
            self._writer.add_message(
                channel_id=channel,
                log_time=int(log_time_ns),
                data=bytes(data),
                publish_time=int(publish_time_ns),
                sequence=int(sequence) & 0xFFFFFFFF,
            )
            self._counts[topic] += 1
            self._t_min = log_time_ns if self._t_min is None else min(self._t_min, log_time_ns)
            self._t_max = log_time_ns if self._t_max is None else max(self._t_max, log_time_ns)

    def attach(self, name: str, data: bytes, media_type: str, time_ns: int = 0) -> None:
        """Keep a file in the bag as an MCAP attachment (`time_ns`: its log and create time)."""
        with self._lock:
            self._check_open()
            self._writer.add_attachment(create_time=time_ns, log_time=time_ns, name=name, media_type=media_type,
                                        data=bytes(data))

    def set_custom_data(self, key: str, value: str) -> None:
        """A key-value pair of the bag information's `custom_data` (rosbag2 keeps strings only)."""
        if not isinstance(key, str) or not isinstance(value, str):
            raise TypeError(f"custom_data holds strings, got {key!r}: {value!r}")
        with self._lock:
            self._check_open()
            self._custom_data[key] = value

    def keep_scenario(self, path: Path | str) -> None:
        """Keep the run's scenario params file in the bag: an attachment of its name (YAML), which custom_data's
        SCENARIO_KEY names, so that an analysis of the bag alone has the run's own settings."""
        path = Path(path)
        self.attach(path.name, path.read_bytes(), "application/yaml")
        self.set_custom_data(SCENARIO_KEY, path.name)

    @property
    def counts(self) -> dict[str, int]:
        """Messages written so far per topic (a copy)."""
        with self._lock:
            return dict(self._counts)

    @property
    def message_count(self) -> int:
        """Messages written so far, all topics."""
        with self._lock:
            return sum(self._counts.values())

    @property
    def closed(self) -> bool:
        """True once close() has run."""
        return self._closed

    def metadata(self) -> dict[str, Any]:
        """The rosbag2 (version 9) bag information for what has been written so far."""
        start = self._t_min if self._t_min is not None else 0
        duration = (self._t_max - self._t_min) if self._t_min is not None and self._t_max is not None else 0
        total = sum(self._counts.values())
        return {
            BAG_INFORMATION: {
                "version": ROSBAG2_METADATA_VERSION,
                "storage_identifier": "mcap",
                "duration": {"nanoseconds": duration},
                "starting_time": {"nanoseconds_since_epoch": start},
                "message_count": total,
                "topics_with_message_count": [
                    {"topic_metadata": dict(meta), "message_count": self._counts[name]}
                    for name, meta in self._topics.items()
                ],
                "compression_format": "",
                "compression_mode": "",
                "relative_file_paths": [self.file_name],
                "files": [
                    {
                        "path": self.file_name,
                        "starting_time": {"nanoseconds_since_epoch": start},
                        "duration": {"nanoseconds": duration},
                        "message_count": total,
                    }
                ],
                "custom_data": dict(self._custom_data) or None,  # None: as rosbag2 writes an empty one
                "ros_distro": ROS_DISTRO,
            }
        }

    def flush(self) -> None:
        """Write the chunk in progress and everything buffered to the file, so that a process killed after this
        loses none of it (`hawkeye bag reindex` makes such a file whole). A no-op once closed."""
        with self._lock:
            if not self._closed:
                self._writer.flush()

    def close(self) -> None:
        """Finish the MCAP file (summary, CRCs) and write metadata.yaml. Safe to call more than once."""
        with self._lock:
            if self._closed:
                return
            self._closed = True
            metadata = self.metadata()
            try:
                # rosbag2_storage_mcap also keeps the bag information inside the file, bare (`version` at the top).
                inside = yaml.safe_dump(metadata[BAG_INFORMATION], default_flow_style=False, sort_keys=False)
                self._writer.add_metadata("rosbag2", {"serialized_metadata": inside})
                self._writer.finish()
            finally:
                self._stream.close()
            (self.directory / "metadata.yaml").write_text(
                yaml.safe_dump(metadata, default_flow_style=False, sort_keys=False), encoding="utf-8")

    def _check_open(self) -> None:
        if self._closed:
            raise RuntimeError(f"bag '{self.directory}' is closed")

    def __enter__(self) -> BagWriter:
        return self

    def __exit__(
        self, exc_type: type[BaseException] | None, exc: BaseException | None, tb: TracebackType | None
    ) -> None:
        self.close()
