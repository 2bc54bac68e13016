"""The scenario params files in config/: the waves scenarios are their calm twins plus the sea, nothing else."""

from __future__ import annotations

from pathlib import Path

import pytest
import yaml

from conftest import scenario_config, scenario_sea
from hawkeye_common.config import ConfigError, from_params
from hawkeye_sim.sea import SeaConfig

CONFIG = Path(__file__).resolve().parents[2] / "config"


@pytest.mark.parametrize("calm, waves", [("paper.yaml", "paper_waves.yaml"),
                                         ("paper_ideal.yaml", "paper_waves_ideal.yaml")])
def test_waves_scenario_is_its_calm_twin_plus_the_sea(calm: str, waves: str) -> None:
    a = yaml.safe_load((CONFIG / calm).read_text())
    b = yaml.safe_load((CONFIG / waves).read_text())
    shared = b["/**"]["ros__parameters"]
    for key in [k for k in shared if k.startswith("sea.")]:
        del shared[key]
    # With the camera in the loop the camera draws the waves and the detector unmixes against the local sea.
    extra = {"/camera": {"wave_texture_contrast"}, "/detector": {"detector.local_sea"}} if "/camera" in b else {}
    for section, keys in extra.items():
        assert set(b.pop(section)["ros__parameters"]) == keys, section
    assert a == b, f"{waves} differs from {calm} in more than the sea"
    cfg = scenario_sea(CONFIG / waves)
    assert cfg.spectrum == "jonswap" and cfg.velocity_amplitude_mps == pytest.approx(0.1)
    assert scenario_sea(CONFIG / calm).spectrum == "none"  # the paper scenario is calm


@pytest.mark.parametrize("name", ["paper.yaml", "paper_ideal.yaml", "paper_waves.yaml", "paper_waves_ideal.yaml"])
def test_paper_scenarios_fly_the_integrator_uav_and_take_the_rigid_body_from_one_key(name: str) -> None:
    from hawkeye_common.flight_plan import FlightPlanConfig
    from hawkeye_sim.plant import make_uav
    from hawkeye_sim.uav import UavConfig
    from hawkeye_sim.uav_integrator import UavModel
    from hawkeye_sim.uav_rigid_body import RigidBodyUav

    sim = yaml.safe_load((CONFIG / name).read_text())["/sim"]["ros__parameters"]
    uav = {key[len("uav."):]: value for key, value in sim.items() if key.startswith("uav.")}
    assert uav and "model" not in uav  # the paper's Eq. (9) UAV by default
    plan = FlightPlanConfig()
    assert isinstance(make_uav(UavConfig(**uav), plan), UavModel)
    assert isinstance(make_uav(UavConfig(**uav, model="rigid_body"), plan), RigidBodyUav)


@pytest.mark.parametrize("path", sorted(CONFIG.glob("*.yaml")), ids=lambda p: p.name)
def test_every_node_flies_the_one_flight_plan_of_the_shared_section(path: Path) -> None:
    """The sim's UAV tracks `flight_plan.*` and the planner predicts the slots from it: a node section of its own
    would give them different plans."""
    data = yaml.safe_load(path.read_text())
    assert any(key.startswith("flight_plan.") for key in data["/**"]["ros__parameters"])
    for name, section in data.items():
        if name != "/**":
            assert not [k for k in section["ros__parameters"] if k.startswith("flight_plan.")], name


@pytest.mark.parametrize("path", sorted(CONFIG.glob("*.yaml")), ids=lambda p: p.name)
def test_a_camera_that_draws_the_sea_sees_the_sims_sea(path: Path) -> None:
    from hawkeye_sim.camera_sim import RenderConfig

    camera = scenario_config(path, "/camera", RenderConfig)
    if camera.wave_texture_contrast > 0.0 or camera.glint_peak_dn > 0.0:
        assert scenario_config(path, "/camera", SeaConfig, "sea.") == scenario_sea(path)


def test_from_params_takes_the_prefixed_fields_and_keeps_the_defaults_of_the_rest() -> None:
    params = {"sea.hs_m": 0.3, "sea.seed": 4, "sea.unknown": 1.0, "hs_m": 9.0, "uav.r1": 0.5}
    cfg = from_params(SeaConfig, params, "sea.")
    assert (cfg.hs_m, cfg.seed, cfg.tp_s) == (0.3, 4, SeaConfig().tp_s)
    assert from_params(SeaConfig, {"hs_m": 9.0}).hs_m == 9.0
    with pytest.raises(ConfigError, match="hs_m"):  # the class's own validation names the key
        from_params(SeaConfig, {"sea.hs_m": -1.0}, "sea.")
