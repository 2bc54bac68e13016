"""rosbag2/MCAP bag writer and ros2msg message definitions, read back with the mcap reader."""

from __future__ import annotations

import sys
from pathlib import Path

import pytest
import yaml
from geometry_msgs.msg import Twist
from mcap.reader import make_reader
from rclpy.serialization import deserialize_message, serialize_message
from sensor_msgs.msg import Image

from hawkeye_bag.messages import MessageDefinitionError, message_definition, message_type_hash
from conftest import rosbag2_information, rosbags_copy
from hawkeye_bag.writer import BagWriter, offered_qos_yaml

SEP = "=" * 80
# What rclpy reports as the type hash of a geometry_msgs/msg/Twist topic (TopicEndpointInfo.topic_type_hash).
TWIST_HASH = "RIHS01_9c45bf16fe0983d80e3cfe750d6835843d265a9a6c46bd2e609fcddde6fb8d2a"
SHARE = Path(sys.prefix) / "share"


def _twist(i: int) -> Twist:
    msg = Twist()
    msg.linear.x = 0.1 * i
    msg.linear.y = -0.5
    msg.angular.z = 1.0 + i
    return msg


def _image() -> Image:
    msg = Image()
    msg.header.stamp.sec = 12
    msg.header.stamp.nanosec = 345
    msg.header.frame_id = "camera_optical"
    msg.height, msg.width = 2, 3
    msg.encoding = "rgb8"
    msg.step = 9
    msg.data = bytes(range(18))
    return msg


QOS = offered_qos_yaml(
    [
        {
            "history": "keep_last",
            "depth": 10,
            "reliability": "reliable",
            "durability": "volatile",
            "deadline": {"sec": 9223372036, "nsec": 854775807},
            "lifespan": {"sec": 9223372036, "nsec": 854775807},
            "liveliness": "automatic",
            "liveliness_lease_duration": {"sec": 9223372036, "nsec": 854775807},
            "avoid_ros_namespace_conventions": False,
        }
    ]
)


def test_twist_definition_is_twist_then_vector3_section() -> None:
    twist = (SHARE / "geometry_msgs/msg/Twist.msg").read_text()
    vector3 = (SHARE / "geometry_msgs/msg/Vector3.msg").read_text()
    expected = (twist + "\n" + SEP + "\nMSG: geometry_msgs/Vector3\n" + vector3).rstrip()
    assert message_definition("geometry_msgs/msg/Twist") == expected
    assert message_definition("geometry_msgs/Twist") == expected


def _write_msgs(root: Path, files: dict[str, str]) -> None:
    for name, text in files.items():
        pkg, typ = name.split("/")
        (root / pkg / "msg").mkdir(parents=True, exist_ok=True)
        (root / pkg / "msg" / f"{typ}.msg").write_text(text)


def test_definition_dependencies_depth_first_sorted_once(tmp_path: Path) -> None:
    _write_msgs(
        tmp_path,
        {
            "demo_msgs/Outer": (
                "# Outer uses Fake in a comment only\n"
                "Header header\n"
                "string<=10 name  # bounded string\n"
                "float64[9] cov\n"
                "wstring w\n"
                "uint8 MODE_A=3\n"
                "  Inner[] items\n"
                "demo_msgs/Inner[<=5] few\n"
                "other_msgs/Leaf leaf\n"
            ),
            "demo_msgs/Inner": "other_msgs/Leaf leaf\nbool[] flags\n",
            "other_msgs/Leaf": "int64 v\n\n",
            "std_msgs/Header": "builtin_interfaces/Time stamp\nstring frame_id\n",
            "builtin_interfaces/Time": "int32 sec\nuint32 nanosec\n",
        },
    )
    got = message_definition("demo_msgs/msg/Outer", share_dirs=[tmp_path])
    outer = (tmp_path / "demo_msgs/msg/Outer.msg").read_text()
    expected = (
        outer
        + f"\n{SEP}\nMSG: demo_msgs/Inner\nother_msgs/Leaf leaf\nbool[] flags\n"
        + f"\n{SEP}\nMSG: other_msgs/Leaf\nint64 v\n\n"
        + f"\n{SEP}\nMSG: std_msgs/Header\nbuiltin_interfaces/Time stamp\nstring frame_id\n"
        + f"\n{SEP}\nMSG: builtin_interfaces/Time\nint32 sec\nuint32 nanosec"
    )
    assert got == expected


def test_image_definition_sections() -> None:
    text = message_definition("sensor_msgs/msg/Image")
    headers = [line for line in text.splitlines() if line.startswith("MSG: ")]
    assert headers == ["MSG: std_msgs/Header", "MSG: builtin_interfaces/Time"]
    assert text.count(SEP) == 2
    assert text.startswith((SHARE / "sensor_msgs/msg/Image.msg").read_text())


def test_missing_definition_names_the_type(tmp_path: Path) -> None:
    with pytest.raises(MessageDefinitionError, match="nope_msgs/msg/Missing"):
        message_definition("nope_msgs/msg/Missing")
    _write_msgs(tmp_path, {"a_msgs/Top": "a_msgs/Gone g\n"})
    with pytest.raises(MessageDefinitionError, match=r"a_msgs/msg/Gone.*needed by a_msgs/Top"):
        message_definition("a_msgs/msg/Top", share_dirs=[tmp_path])
    with pytest.raises(MessageDefinitionError, match="not of the form"):
        message_definition("Twist")


@pytest.mark.parametrize("compression", ["none", "lz4", "zstd"])
def test_bag_round_trip(tmp_path: Path, compression: str) -> None:
    bag_dir = tmp_path / "run1"
    twists = [_twist(i) for i in range(5)]
    image = _image()
    with BagWriter(bag_dir, compression=compression, chunk_size=256) as bag:
        bag.add_topic("/usv_1/cmd_vel", "geometry_msgs/msg/Twist", QOS)
        bag.add_topic("/usv_2/cmd_vel", "geometry_msgs/msg/Twist")
        bag.add_topic("/uav/camera/image_raw", "sensor_msgs/msg/Image", QOS)
        for i, msg in enumerate(twists):
            bag.write("/usv_1/cmd_vel", serialize_message(msg), 1_000 + 10 * i, 990 + 10 * i)
        bag.write("/uav/camera/image_raw", serialize_message(image), 1_025, 1_020)
        assert bag.counts == {"/usv_1/cmd_vel": 5, "/usv_2/cmd_vel": 0, "/uav/camera/image_raw": 1}
    assert sorted(p.name for p in bag_dir.iterdir()) == ["metadata.yaml", "run1_0.mcap"]

    with open(bag_dir / "run1_0.mcap", "rb") as f:
        reader = make_reader(f, validate_crcs=True)
        header = reader.get_header()
        assert header.profile == "ros2"
        assert "hawkeye" in header.library
        summary = reader.get_summary()
        assert summary is not None
        schemas = {s.name: s for s in summary.schemas.values()}
        assert set(schemas) == {"geometry_msgs/msg/Twist", "sensor_msgs/msg/Image"}
        assert {s.encoding for s in schemas.values()} == {"ros2msg"}
        assert schemas["geometry_msgs/msg/Twist"].data.decode() == message_definition("geometry_msgs/msg/Twist")
        channels = {c.topic: c for c in summary.channels.values()}
        assert {c.message_encoding for c in channels.values()} == {"cdr"}
        assert channels["/usv_1/cmd_vel"].metadata["offered_qos_profiles"] == QOS
        assert channels["/usv_2/cmd_vel"].metadata["offered_qos_profiles"] == "[]"
        assert channels["/usv_1/cmd_vel"].schema_id == channels["/usv_2/cmd_vel"].schema_id
        got_twists, got_images = [], []
        for schema, channel, message in reader.iter_messages():
            if channel.topic == "/usv_1/cmd_vel":
                assert schema.name == "geometry_msgs/msg/Twist"
                got_twists.append((message.log_time, message.publish_time, deserialize_message(message.data, Twist)))
            else:
                assert channel.topic == "/uav/camera/image_raw"
                got_images.append((message.log_time, message.publish_time, deserialize_message(message.data, Image)))
        meta_records = {m.name: m.metadata for m in reader.iter_metadata()}
    assert got_twists == [(1_000 + 10 * i, 990 + 10 * i, m) for i, m in enumerate(twists)]
    assert got_images == [(1_025, 1_020, image)]

    info = yaml.safe_load((bag_dir / "metadata.yaml").read_text())["rosbag2_bagfile_information"]
    # Inside the file the bag information stands bare, as rosbag2_storage_mcap reads it.
    assert yaml.safe_load(meta_records["rosbag2"]["serialized_metadata"]) == info
    assert info["version"] == 9
    assert info["storage_identifier"] == "mcap"
    assert info["ros_distro"] == "jazzy"
    assert info["message_count"] == 6
    assert info["starting_time"] == {"nanoseconds_since_epoch": 1_000}
    assert info["duration"] == {"nanoseconds": 40}
    assert info["relative_file_paths"] == ["run1_0.mcap"]
    assert info["files"] == [
        {"path": "run1_0.mcap", "starting_time": {"nanoseconds_since_epoch": 1_000}, "duration": {"nanoseconds": 40},
         "message_count": 6}
    ]
    assert (info["compression_format"], info["compression_mode"]) == ("", "")
    topics = {t["topic_metadata"]["name"]: t for t in info["topics_with_message_count"]}
    assert {n: t["message_count"] for n, t in topics.items()} == {
        "/usv_1/cmd_vel": 5, "/usv_2/cmd_vel": 0, "/uav/camera/image_raw": 1
    }
    tm = topics["/usv_1/cmd_vel"]["topic_metadata"]
    assert tm["type"] == "geometry_msgs/msg/Twist"
    assert tm["serialization_format"] == "cdr"
    assert tm["type_description_hash"] == TWIST_HASH
    assert channels["/usv_1/cmd_vel"].metadata["topic_type_hash"] == TWIST_HASH
    assert info["custom_data"] is None
    assert tm["offered_qos_profiles"] == yaml.safe_load(QOS)
    assert tm["offered_qos_profiles"][0]["reliability"] == "reliable"
    assert topics["/usv_2/cmd_vel"]["topic_metadata"]["offered_qos_profiles"] == []


def test_type_hashes_are_those_rclpy_reports(ros_context) -> None:
    import rclpy

    assert message_type_hash("geometry_msgs/Twist") == TWIST_HASH
    node = rclpy.create_node("hashes", context=ros_context)
    node.create_publisher(Image, "/image", 1)
    [info] = node.get_publishers_info_by_topic("/image")
    assert message_type_hash("sensor_msgs/msg/Image") == str(info.topic_type_hash)
    node.destroy_node()
    with pytest.raises(MessageDefinitionError, match="nope_msgs/msg/Missing"):
        message_type_hash("nope_msgs/msg/Missing")


def test_the_bag_has_the_rosbag2_metadata_the_rosbags_writer_gives_the_same_messages(tmp_path: Path) -> None:
    """rosbags (an independent rosbag2 reader and writer) copies a BagWriter bag; the two bags' metadata.yaml and
    in-file bag information agree on everything but the writer's name and the file's, and so do the MCAP channels'
    encodings, QoS and schema names."""
    ours, theirs = tmp_path / "ours" / "run", tmp_path / "theirs" / "run"
    with BagWriter(ours) as bag:
        bag.add_topic("/usv_1/cmd_vel", "geometry_msgs/msg/Twist", QOS)
        bag.add_topic("/usv_2/cmd_vel", "geometry_msgs/msg/Twist")
        bag.add_topic("/uav/camera/image_raw", "sensor_msgs/msg/Image", QOS)
        for i in range(5):
            bag.write("/usv_1/cmd_vel", serialize_message(_twist(i)), 1_000 + 10 * i, 1_000 + 10 * i)
        bag.write("/uav/camera/image_raw", serialize_message(_image()), 1_025, 1_025)
        bag.keep_scenario(Path(__file__).resolve().parents[2] / "config" / "paper.yaml")
    theirs.parent.mkdir()
    rosbags_copy(ours, theirs)
    ours_meta, ours_inside, ours_channels = rosbag2_information(ours)
    assert (ours_meta, ours_inside, ours_channels) == rosbag2_information(theirs)
    assert ours_inside == ours_meta["rosbag2_bagfile_information"]
    assert ours_inside["custom_data"] == {"hawkeye.scenario": "paper.yaml"}


def test_refuses_to_overwrite_non_empty_directory(tmp_path: Path) -> None:
    bag_dir = tmp_path / "bag"
    bag_dir.mkdir()
    BagWriter(bag_dir).close()  # an existing empty directory is fine
    with pytest.raises(FileExistsError, match="not empty"):
        BagWriter(bag_dir)
    assert sorted(p.name for p in bag_dir.iterdir()) == ["bag_0.mcap", "metadata.yaml"]


def test_writer_misuse_is_reported(tmp_path: Path) -> None:
    with pytest.raises(ValueError, match="compression"):
        BagWriter(tmp_path / "a", compression="gzip")
    bag = BagWriter(tmp_path / "b")
    bag.add_topic("/x", "geometry_msgs/msg/Twist")
    assert bag.add_topic("/x", "geometry_msgs/Twist") == bag.add_topic("/x", "geometry_msgs/msg/Twist")
    with pytest.raises(ValueError, match="already registered"):
        bag.add_topic("/x", "sensor_msgs/msg/Image")
    with pytest.raises(KeyError, match="/y"):
        bag.write("/y", b"", 0, 0)
    with pytest.raises(ValueError, match="YAML sequence"):
        bag.add_topic("/z", "geometry_msgs/msg/Twist", "reliability: reliable")
    bag.close()
    bag.close()
    with pytest.raises(RuntimeError, match="closed"):
        bag.write("/x", b"", 0, 0)
    info = yaml.safe_load((tmp_path / "b" / "metadata.yaml").read_text())["rosbag2_bagfile_information"]
    assert info["message_count"] == 0
    assert [t["topic_metadata"]["name"] for t in info["topics_with_message_count"]] == ["/x"]


def test_bag_info_compares_recorded_with_published_counts():
    from hawkeye_tools.bag_info import BagInfo, TopicInfo, format_info

    topics = [TopicInfo("/a", "std_msgs/msg/String", 3), TopicInfo("/b", "std_msgs/msg/String", 2),
              TopicInfo("/rosout", "rcl_interfaces/msg/Log", 7)]
    info = BagInfo(["x_0.mcap"], 100, "mcap", "jazzy", 0, 10**9, topics,
                   published_by={"/n": {"/a": 3, "/b": 1, "/c": 1}, "/m": {"/b": 3}})
    # /c was reported but never recorded; /rosout has no report and is not judged.
    assert info.incomplete() == {"/b": (2, 4), "/c": (0, 1)}
    text = format_info(info)
    assert "Topic: /a | Type: std_msgs/msg/String | Count: 3 | Published: 3 |" in text
    assert "Topic: /rosout | Type: rcl_interfaces/msg/Log | Count: 7 | Serialization" in text
    assert "Completeness:      LOST /b 2/4, /c 0/1" in text
    complete = BagInfo(["x_0.mcap"], 100, "mcap", "jazzy", 0, 10**9, topics[:1], published_by={"/n": {"/a": 3}})
    assert complete.incomplete() == {}
    assert "every message of the 1 topics with publisher reports" in format_info(complete)


def test_bag_info_reads_every_prefix_of_a_bag_the_messages_of_its_whole_chunks(tmp_path: Path) -> None:
    """A file cut anywhere (a recorder killed, or read while it writes), even inside its magic or empty."""
    from hawkeye_tools.bag_info import read_info

    with BagWriter(tmp_path / "whole", chunk_size=200) as bag:
        bag.add_topic("/cmd", "geometry_msgs/msg/Twist", QOS)
        for i in range(40):
            bag.write("/cmd", serialize_message(_twist(i)), 1_000 + i, 1_000 + i)
    data = (tmp_path / "whole" / "whole_0.mcap").read_bytes()
    cut = tmp_path / "cut"
    cut.mkdir()
    counts = []
    for size in [*range(0, 16), *range(16, len(data), 37)]:
        (cut / "cut_0.mcap").write_bytes(data[:size])
        info = read_info(cut)
        assert "not finalised" in info.files[0]
        counts.append(info.message_count)
    assert counts == sorted(counts) and counts[0] == 0 and 0 < counts[-1] <= 40
    (cut / "cut_0.mcap").write_bytes(data)
    assert read_info(cut).message_count == 40
