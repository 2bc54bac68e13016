"""Where a rosbag2 bag keeps its MCAP file, and the scenario a Hawk-eye bag keeps."""

from __future__ import annotations

from pathlib import Path

import yaml


def mcap_file(bag: Path | str) -> Path:
    """The MCAP file of a bag: `bag` itself if it is a .mcap file, else the one its metadata.yaml names, else the
    only *.mcap in the directory. FileNotFoundError otherwise (a split bag is not supported)."""
    bag = Path(bag)
    if bag.is_file() and bag.suffix == ".mcap":
        return bag
    if not bag.is_dir():
        raise FileNotFoundError(f"no .mcap file in '{bag}': no such bag directory")
    meta = bag / "metadata.yaml"
    if meta.is_file():
        info = (yaml.safe_load(meta.read_text(encoding="utf-8")) or {}).get("rosbag2_bagfile_information", {})
        files = info.get("relative_file_paths") or []
        if len(files) > 1:
            raise FileNotFoundError(f"bag '{bag}' is split into {len(files)} files; only one is supported")
        if files and (bag / files[0]).is_file():
            return bag / files[0]
    found = sorted(bag.glob("*.mcap"))
    if len(found) != 1:
        raise FileNotFoundError(f"no .mcap file in '{bag}'" if not found else
                                f"bag directory '{bag}' holds {len(found)} .mcap files, expected one")
    return found[0]


def bag_scenario(bag: Path | str) -> tuple[str, bytes] | None:
    """(file name, contents) of the scenario params file a bag keeps (hawkeye_bag.writer.BagWriter.keep_scenario),
    None when it keeps none. Its custom_data names the attachment: metadata.yaml's, else that of the bag information
    inside the MCAP file."""
    from mcap.reader import make_reader

    from hawkeye_bag.writer import BAG_INFORMATION, SCENARIO_KEY

    path = mcap_file(bag)
    meta = path.parent / "metadata.yaml"
    info = (yaml.safe_load(meta.read_text(encoding="utf-8")) or {}).get(BAG_INFORMATION, {}) if meta.is_file() else {}
    with open(path, "rb") as f:
        reader = make_reader(f)
        if not info:
            records = {m.name: m.metadata for m in reader.iter_metadata()}
            info = yaml.safe_load(records.get("rosbag2", {}).get("serialized_metadata", "")) or {}
        name = (info.get("custom_data") or {}).get(SCENARIO_KEY)
        if name is None:
            return None
        for attachment in reader.iter_attachments():
            if attachment.name == name:
                return name, attachment.data
    raise FileNotFoundError(f"bag '{bag}' names its scenario '{name}' but holds no attachment of that name")
