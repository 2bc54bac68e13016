"""The hull colours' separability check (hawkeye_perception.colours.check_colours), the detector node's start-up
check built on it (detector_node.detector_hulls) and the launcher's, which stop a scenario whose colours the detector
cannot tell apart before any node starts, with one line naming the two hulls, the key and the file."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
import yaml

from hawkeye_common.appearance import DEFAULT_HULL_COLOURS, DEFAULT_SEA_RGB, HullAppearance, default_hulls
from hawkeye_common.config import ConfigError, MappingParams
from hawkeye_common.scene import AppearanceConfig
from hawkeye_perception.colours import check_colours, colour_margins
from hawkeye_perception.detector import DetectorConfig
from hawkeye_perception.detector_node import detector_hulls
from hawkeye_tools.bringup import main as bringup

ROOT = Path(__file__).resolve().parents[2]
DEFAULTS = DetectorConfig()


def test_the_eight_default_colours_are_told_apart_at_the_default_thresholds() -> None:
    """The first four are the paper scenarios'; every colour a hull shows stays at least 10 rgb8 units out of
    every other hull's seeds (12 measured), and none of them at the old colour_tolerance of 60."""
    assert DEFAULT_HULL_COLOURS[:4] == ((220, 40, 40), (40, 200, 60), (235, 205, 30), (210, 60, 210))
    hulls = default_hulls(8)
    check_colours(hulls, DEFAULT_SEA_RGB, DEFAULTS.colour_tolerance, DEFAULTS.min_body_fraction)
    assert colour_margins(hulls, DEFAULT_SEA_RGB, DEFAULTS.colour_tolerance, DEFAULTS.min_body_fraction).min() > 10.0
    with pytest.raises(ValueError, match="cannot be told apart at detector colour_tolerance 60"):
        check_colours(hulls, DEFAULT_SEA_RGB, 60.0, DEFAULTS.min_body_fraction)


def test_usvs_beyond_the_listed_colours_take_the_unlisted_defaults() -> None:
    look = AppearanceConfig(hull_rgb=(40, 200, 60, 10, 10, 250))
    assert look.body_colours(4) == ((40, 200, 60), (10, 10, 250), (220, 40, 40), (235, 205, 30))
    with pytest.raises(ConfigError, match="hull_rgb"):
        AppearanceConfig(hull_rgb=(1, 2, 3)).body_colours(10)


def test_the_start_up_check_names_the_two_hulls_and_the_key() -> None:
    params = {"n_usv": 3, "appearance.hull_rgb": [220, 40, 40, 40, 200, 60, 225, 45, 40]}
    with pytest.raises(ConfigError, match=r"appearance\.hull_rgb.*usv_1 \(220, 40, 40\) and usv_3 \(225, 45, 40\)"):
        detector_hulls(MappingParams(params))
    setup = detector_hulls(MappingParams({"n_usv": 8}))  # the defaults need no colours listed
    assert [h.body_rgb for h in setup.hulls] == list(DEFAULT_HULL_COLOURS)
    with pytest.raises(ConfigError, match=r"appearance\.hull_rgb.*usv_1.*marker.*collinear"):
        # A marker on the sea -> body line: body and marker fractions cannot be told apart.
        detector_hulls(MappingParams({"n_usv": 1, "appearance.hull_rgb": [220, 40, 40],
                                      "appearance.marker_rgb": [124, 56, 79]}))


def bad_scenario(tmp_path: Path) -> Path:
    """paper.yaml with usv_4 nearly usv_1's red."""
    cfg = yaml.safe_load((ROOT / "config" / "paper.yaml").read_text())
    section = next(v["ros__parameters"] for v in cfg.values() if "appearance.hull_rgb" in v["ros__parameters"])
    section["appearance.hull_rgb"] = [220, 40, 40, 40, 200, 60, 235, 205, 30, 225, 45, 40]
    path = tmp_path / "bad_colours.yaml"
    path.write_text(yaml.safe_dump(cfg))
    return path


@pytest.mark.parametrize("mode", [[], ["--in-process"]])
def test_the_launcher_refuses_inseparable_colours_before_any_node_starts(tmp_path: Path, capsys, mode) -> None:
    path = bad_scenario(tmp_path)
    assert bringup.main(["--config", str(path), "--no-record", *mode]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1, err
    assert str(path) in err[0] and "appearance.hull_rgb" in err[0]
    assert "usv_1 (220, 40, 40) and usv_4 (225, 45, 40) cannot be told apart" in err[0]
    assert not (ROOT / "results" / path.stem).exists()


def test_colours_pass_the_check_only_as_far_apart_as_the_tolerance_needs() -> None:
    """A colour moved towards another by steps: the check refuses it from where one's seeds take the other's."""
    red, sea = np.array([220.0, 40.0, 40.0]), DEFAULT_SEA_RGB
    refused = []
    for shift in range(0, 120, 10):
        other = HullAppearance(tuple(int(c) for c in red + [0.0, 0.0, 120.0 - shift]))
        try:
            check_colours([HullAppearance((220, 40, 40)), other], sea, DEFAULTS.colour_tolerance,
                          DEFAULTS.min_body_fraction)
            refused.append(False)
        except ValueError:
            refused.append(True)
    assert refused[0] is False and refused[-1] is True
    assert refused == sorted(refused)  # once too close, closer stays refused
