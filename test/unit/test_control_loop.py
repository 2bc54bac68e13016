"""One USV's controller over frames that come in part, late or not at all (hawkeye_control.controller.ControlLoop),
and its safety layers on a picture that has aged by the time the command acts."""

from __future__ import annotations

import copy
import math

import numpy as np
import pytest

from hawkeye_common.interfaces import Reference
from hawkeye_common.kinematics import step_unicycle
from hawkeye_common.usv import ControlPointConfig, HullConfig, SafetyConfig, UsvLimits
from hawkeye_control.baselines import ControlLawConfig
from hawkeye_control.controller import ControlLoop, UsvController, carried_forward
from hawkeye_control.fsmc import FsmcConfig
from hawkeye_control.prediction import LossConfig
from hawkeye_control.wave_filter import WaveFilterConfig

STEP = 50_000_000


def _core(**safety: float) -> UsvController:
    return UsvController(FsmcConfig(), ControlLawConfig(), UsvLimits(), ControlPointConfig(), LossConfig(),
                         WaveFilterConfig(), SafetyConfig(**safety), HullConfig())


def _reference(k: int, own: np.ndarray | None = None) -> Reference:
    """Frame k's reference on a bend (x = t, y = t^2 / 2 + t^3 / 6), the point 0.1 m ahead of the slot and a
    little off it, as the APF's terms would put it."""
    t = 0.05 * k
    position = np.array([t, 0.5 * t * t + t ** 3 / 6.0])
    velocity = np.array([1.0, t + 0.5 * t * t])
    return Reference(k * STEP, position + [3.1, 0.01 * math.sin(7.0 * t)], velocity, position + [3.0, 0.0], velocity,
                     own=None if own is None else np.array([*own, 0.0, 0.0, 0.0]))


def _poses(n: int) -> list[np.ndarray]:
    """A hull behind its reference, as the frames see it (its motion does not matter to what is compared)."""
    return [np.array([2.0 + 0.06 * k, -0.3 + 0.01 * k, 0.1]) for k in range(n)]


def _commands(loop: ControlLoop, frames: range, poses: list[np.ndarray]) -> list[tuple[float, float]]:
    out = []
    for k in frames:
        cmd = loop.step(k * STEP, 0.0, _reference(k, poses[k]), poses[k])
        out.append((cmd.v, cmd.w))
    return out


def test_a_frame_stepped_in_part_and_then_whole_answers_as_if_it_had_come_whole() -> None:
    poses = _poses(8)
    whole, lossy = ControlLoop(_core(), 0.5, corrections=True), ControlLoop(_core(), 0.5, corrections=True)
    expected = _commands(whole, range(8), poses)
    assert _commands(lossy, range(3), poses) == expected[:3]
    partial = lossy.step(3 * STEP, 0.0, pose=poses[3])  # its reference carried forward from frame 2
    corrected = lossy.step(3 * STEP, 0.0, _reference(3, poses[3]), poses[3])  # ... which comes after all
    assert (partial.v, partial.w) != expected[3]
    assert (corrected.v, corrected.w) == expected[3]
    assert _commands(lossy, range(4, 8), poses) == expected[4:]  # the partial step was taken back whole


def test_without_corrections_a_frame_stepped_again_is_a_frame_0_s_later() -> None:
    loop, poses = ControlLoop(_core(), 0.5), _poses(2)
    _commands(loop, range(2), poses)
    assert loop.step(STEP, 0.0, _reference(1, poses[1]), poses[1]) is not None


def test_a_blind_answer_is_the_law_on_the_dead_reckoned_pose_and_takes_no_step() -> None:
    poses = _poses(8)
    plain, blind = ControlLoop(_core(), 0.5), ControlLoop(_core(), 0.5)
    _commands(plain, range(3), poses)
    _commands(blind, range(3), poses)
    probe = copy.deepcopy(plain.core)
    last = _commands(copy.deepcopy(plain), range(2, 3), poses)[0]
    reckoned = step_unicycle(poses[2][None, :], np.array([last[0]]), np.array([last[1]]), 0.05)[0]
    cmd = blind.blind(3 * STEP, 0.0)
    ref = carried_forward(_reference(2, poses[2]), 3 * STEP, blind._motion)
    expected = probe.step(3 * STEP, reckoned, ref, 0.0, 0.05)
    assert (cmd.v, cmd.w) == pytest.approx((expected.v, expected.w), abs=1e-9)
    # Frame 3's inputs never came: the next frames answer as if the blind command had not been (no delay here, so
    # no command on its way counts), the controller state untouched by it.
    frames = [k for k in range(4, 8)]
    assert [(c.v, c.w) for c in (blind.step(k * STEP, 0.0, _reference(k, poses[k]), poses[k]) for k in frames)] == \
        [(c.v, c.w) for c in (plain.step(k * STEP, 0.0, _reference(k, poses[k]), poses[k]) for k in frames)]
    assert blind.blind(7 * STEP, 0.0) is None  # not later than the last frame stepped


def test_with_nothing_recent_to_carry_forward_there_is_nothing_to_go_on() -> None:
    loop, poses = ControlLoop(_core(), 0.5), _poses(20)
    assert loop.blind(STEP, 0.0) is None  # no frame yet
    _commands(loop, range(1), poses)
    assert loop.step(10 * STEP, 0.0, pose=poses[10]) is not None  # 0.5 s on: carried forward
    assert loop.step(11 * STEP, 0.0, pose=poses[11]) is None
    assert loop.blind(12 * STEP, 0.0) is None
    with pytest.raises(ValueError, match="answered blind"):
        loop.step(13 * STEP, 0.0)


@pytest.mark.parametrize("delay_s", [0.0, 0.1, 0.2])
def test_the_barrier_keeps_apart_the_hulls_as_they_will_be_when_the_command_acts(delay_s: float) -> None:
    """Two hulls head-on, 3.2 m apart in the picture, the other closing at 1.5 m/s: by the time a command made
    `delay_s` after the picture acts, the other has come on by 1.5 delay_s. The speed command takes its half of the
    barrier on where the two will be then, with the safety distance grown by age_margin_mps per second of the
    picture's age: 2 d.g v <= (gamma dt / 2) h, g the centre's motion per m/s over the step. (It stands on: the
    velocity obstacles leave its command to the barrier.)"""
    core, dt, gamma = _core(age_margin_mps=1.0), 0.05, SafetyConfig().barrier_rate
    own, other = np.array([0.0, 0.0, 0.0]), np.array([3.2, 0.0, math.pi, -1.5, 0.0, 0.0])
    ref = Reference(0, np.array([10.1, 0.0]), np.array([1.5, 0.0]), np.array([10.0, 0.0]), np.array([1.5, 0.0]),
                    own=np.array([*own, 0.0, 0.0, 0.0]), neighbours=other[None, :], shares=np.array([0.0]))
    cmd = core.step(0, own, ref, delay_s)
    distance = 2.25 + 1.0 * delay_s
    gap = 3.2 - 1.5 * delay_s  # when the command acts: the own hull has had no command yet, the other came on
    half = 0.5 * cmd.w * dt
    g = dt * (math.sin(half) / half if half else 1.0) * math.cos(half)
    assert 2.0 * gap * g * cmd.v <= 0.5 * gamma * dt * (gap ** 2 - distance ** 2) + 1e-9
    if delay_s == 0.2:
        assert cmd.v < _core().step(0, own, ref, 0.0).v - 0.5  # the older the picture, the more it slows
