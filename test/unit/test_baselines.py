"""Baseline control laws (hawkeye_control.baselines) against their formulas, and the comparison tool's helpers."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest
import yaml

from hawkeye_common.config import ConfigError
from hawkeye_common.usv import UsvLimits
from hawkeye_control.baselines import ControlLawConfig, PlainSmc, ProportionalLaw, make_controller
from hawkeye_control.fsmc import FsmcConfig, FuzzySlidingModeController

CFG = FsmcConfig()
LIMITS = UsvLimits()
L = 0.5  # m, the control point


def _world_velocity(out, theta: float, l: float) -> np.ndarray:
    """T (Eq. 7): the control point's world velocity for (v, w) at heading theta."""
    c, s = math.cos(theta), math.sin(theta)
    return np.array([c * out.v - l * s * out.w, s * out.v + l * c * out.w])


def test_plain_smc_is_the_linear_surface_with_a_sign() -> None:
    law = ControlLawConfig(law="smc", smc_lambda=2.0, smc_gain_mps=0.3)
    ctl = PlainSmc(law, LIMITS, L)
    pose, ref_v = np.array([1.0, 2.0, 0.4]), np.array([0.6, 0.1])
    ref_p = ctl.control_point(pose) - np.array([0.05, -0.02])  # E = (0.05, -0.02)
    out = ctl.step(0.1, pose, ref_p, ref_v)
    np.testing.assert_allclose(out.S, [0.05, -0.02])  # no integral yet
    want = ref_v - 2.0 * np.array([0.05, -0.02]) - 0.3 * np.array([1.0, -1.0])
    np.testing.assert_allclose(_world_velocity(out, 0.4, 0.5), want, atol=1e-12)
    np.testing.assert_allclose(ctl.integral, 0.1 * np.array([0.05, -0.02]))
    again = ctl.step(0.1, pose, ref_p, ref_v)
    np.testing.assert_allclose(again.S, np.array([0.05, -0.02]) * (1.0 + 2.0 * 0.1))
    layered = PlainSmc(ControlLawConfig(law="smc", smc_boundary_m=0.1), LIMITS, L).step(0.0, pose, ref_p, ref_v)
    np.testing.assert_allclose(_world_velocity(layered, 0.4, 0.5),
                               ref_v - np.array([0.05, -0.02]) - 0.3 * np.array([0.5, -0.2]), atol=1e-12)


def test_proportional_law_is_feed_forward_minus_gain_times_error() -> None:
    ctl = ProportionalLaw(ControlLawConfig(law="p", p_gain=1.5), LIMITS, L)
    pose, ref_v = np.array([0.0, 0.0, 0.8]), np.array([0.3, 0.2])
    ref_p = ctl.control_point(pose) + np.array([0.1, 0.2])  # E = (-0.1, -0.2)
    out = ctl.step(0.05, pose, ref_p, ref_v)
    np.testing.assert_allclose(_world_velocity(out, 0.8, 0.5), ref_v + 1.5 * np.array([0.1, 0.2]), atol=1e-12)
    assert not out.saturated


def test_make_controller_and_config_validation() -> None:
    assert type(make_controller(CFG, ControlLawConfig(), LIMITS, L)) is FuzzySlidingModeController
    assert type(make_controller(CFG, ControlLawConfig(law="smc"), LIMITS, L)) is PlainSmc
    assert type(make_controller(CFG, ControlLawConfig(law="p"), LIMITS, L)) is ProportionalLaw
    for values, key in (({"law": "pid"}, "law"), ({"smc_gain_mps": 0.0}, "smc_gain_mps"),
                        ({"smc_boundary_m": -1.0}, "smc_boundary_m"), ({"p_gain": -2.0}, "p_gain")):
        with pytest.raises(ConfigError) as err:
            ControlLawConfig(**values)
        assert err.value.key == key


def test_comparison_sets_the_law_of_every_controller_and_nothing_else(tmp_path: Path) -> None:
    from hawkeye_eval.compare import table, with_law

    scenario = Path(__file__).resolve().parents[2] / "config" / "paper_waves_ideal.yaml"
    copy = yaml.safe_load(with_law(scenario, "smc", tmp_path).read_text())
    original = yaml.safe_load(scenario.read_text())
    assert copy["/**/controller"]["ros__parameters"].pop("law") == "smc"
    assert copy == original
    summary = {"convergence_times_s": {"0.05": 30.8}, "convergence_time_s": None, "steady_state_max_error_m": 0.0129,
               "steady_state_rms_error_m": 0.0032, "control_effort": 2.25, "chattering_radps_per_step": 0.53}
    lines = table([("paper_waves_ideal.yaml", "fsmc", summary)]).splitlines()
    assert lines[2] == "| paper_waves_ideal.yaml | fsmc | 30.8 | n/a | 12.9 | 3.2 | 2.25 | 0.53 |"
