"""Where a rosbag2 bag keeps its MCAP file."""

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
