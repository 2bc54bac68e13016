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
    from hawkeye_sim.uav import RigidBodyUav, UavConfig, UavModel, make_uav

    sim = yaml.safe_load((CONFIG / name).read_text())["/sim"]["ros__parameters"]
    uav = {key[len("uav."):]: value for key, value in sim.items() if key.startswith("uav.")}
    assert uav and "model" not in uav  # the paper's Eq. (9) UAV by default
    assert isinstance(make_uav(UavConfig(**uav)), UavModel)
    assert isinstance(make_uav(UavConfig(**uav, model="rigid_body")), RigidBodyUav)


@pytest.mark.parametrize("path", sorted(CONFIG.glob("*.yaml")), ids=lambda p: p.name)
def test_the_planner_knows_the_flight_plan_the_uav_flies(path: Path) -> None:
    from hawkeye_planner.planner import PlannerConfig
    from hawkeye_sim.uav import UavConfig

    uav = scenario_config(path, "/sim", UavConfig, "uav.")
    plan = scenario_config(path, "/planner", PlannerConfig)
    assert plan.flight_plan == uav.reference
    if uav.reference == "sine":
        assert (plan.flight_plan_amplitude_m, plan.flight_plan_omega_radps) == (uav.sine_amplitude_m,
                                                                                uav.sine_omega_radps)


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
