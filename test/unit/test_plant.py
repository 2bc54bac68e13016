"""The plant's step (hawkeye_sim.plant) with commands that switch within it, as in real time a command is applied
from its arrival on: against straight-line motion worked out by hand, and against the commands held."""

from __future__ import annotations

import numpy as np
import pytest

from hawkeye_common.flight_plan import FlightPlanConfig
from hawkeye_common.usv import UsvLimits
from hawkeye_sim.fossen import FossenUsvConfig
from hawkeye_sim.plant import Plant, PlantConfig
from hawkeye_sim.sea import SeaConfig
from hawkeye_sim.uav import UavConfig

DT = 0.05


def _plant(dynamics: str = "kinematic", **settings: float) -> Plant:
    cfg = PlantConfig(step_s=DT, usv_dynamics=dynamics, usv_initial_poses=(0.0, 0.0, 0.0, 10.0, 0.0, np.pi / 2),
                      **settings)
    return Plant(cfg, UavConfig(), FlightPlanConfig(), UsvLimits(), SeaConfig(),
                 FossenUsvConfig() if dynamics == "fossen" else None)


@pytest.mark.parametrize("f", [0.1, 0.3, 0.75])
def test_a_command_switched_within_the_step_moves_the_hull_by_each_stretch(f: float) -> None:
    plant = _plant()
    plant.command(0, 0.4, 0.0)
    plant.command(1, 1.0, 0.0)
    assert plant.advance([(f, 0, 1.2, 0.0)]) == 0
    # Straight ahead: 0.4 m/s for f dt, then 1.2 m/s; USV 2 (heading north) holds 1 m/s all the step.
    assert plant.usv[0] == pytest.approx([0.4 * f * DT + 1.2 * (1.0 - f) * DT, 0.0, 0.0], abs=1e-12)
    assert plant.usv[1] == pytest.approx([10.0, DT, np.pi / 2], abs=1e-12)
    assert plant.commands[0].tolist() == [1.2, 0.0] and plant.k == 1


def test_switches_apply_in_order_and_one_at_the_start_is_a_command_held_over_the_step() -> None:
    held, switched = _plant(), _plant()
    held.command(0, 0.8, 0.3)
    held.advance()
    switched.command(0, 0.1, 0.0)
    switched.advance([(0.0, 0, 0.8, 0.3)])
    assert np.array_equal(held.usv, switched.usv)
    plant = _plant()
    plant.advance([(0.5, 0, 1.0, 0.0), (0.25, 0, 0.5, 0.0)])  # 0 until 0.25, 0.5 until 0.5, then 1.0
    assert plant.usv[0, 0] == pytest.approx(0.5 * 0.25 * DT + 1.0 * 0.5 * DT, abs=1e-12)


def test_a_non_finite_switch_is_refused_and_the_command_kept() -> None:
    plant = _plant()
    plant.command(0, 0.5, 0.0)
    assert plant.advance([(0.5, 0, float("nan"), 0.0)]) == 1
    assert plant.usv[0, 0] == pytest.approx(0.5 * DT, abs=1e-12)
    with pytest.raises(ValueError, match="later step"):
        plant.advance([(1.0, 0, 1.0, 0.0)])


def test_the_otter_answers_a_later_command_later() -> None:
    speeds = []
    for f in (0.0, 0.5, 0.9):
        plant = _plant("fossen")
        for _ in range(4):
            plant.advance([(f, 0, 1.5, 0.0)])
        speeds.append(plant.fossen.nu[0, 0])
    assert speeds[0] > speeds[1] > speeds[2] > 0.0


@pytest.mark.parametrize("cuts", [(), (0.3,), (0.05, 0.5, 0.52)])
def test_the_otters_step_cut_where_commands_arrive_takes_the_steps_substeps_shared_by_its_stretches(
        cuts: tuple[float, ...], monkeypatch: pytest.MonkeyPatch) -> None:
    """Each stretch takes its share of the step's substeps (rounded up): no substep is longer than in a whole
    step, and a step cut in k places costs at most k substeps more. Uncut, the step is the configured one."""
    plant = _plant("fossen")
    taken: list[tuple[float, int]] = []
    step = type(plant.fossen).step

    def counted(self, pose, v_cmd, w_cmd, dt, water_xy=None, force_xy=None, substeps=None):  # type: ignore[no-untyped-def]
        taken.append((dt, substeps))
        return step(self, pose, v_cmd, w_cmd, dt, water_xy, force_xy, substeps)

    monkeypatch.setattr(type(plant.fossen), "step", counted)
    plant.advance([(f, 0, 1.0, 0.1) for f in cuts])
    n = FossenUsvConfig().substeps
    assert sum(s for _, s in taken) <= n + len(cuts)
    assert all(dt / s <= DT / n * (1.0 + 1e-9) for dt, s in taken)
    if not cuts:
        assert taken == [(DT, n)]


@pytest.mark.parametrize("model", ["integrator", "rigid_body"])
def test_the_uav_integrated_ahead_of_the_step_is_the_uav_the_step_would_give(model: str) -> None:
    """prepare() integrates the UAV over the coming step while the step's commands are awaited; the plant then
    steps exactly as without it, whenever it was called, and a step that was not prepared is integrated then."""
    cfg = PlantConfig(step_s=DT, usv_initial_poses=(0.0, 0.0, 0.0, 10.0, 0.0, np.pi / 2))
    plants = [Plant(cfg, UavConfig(model=model), FlightPlanConfig(), UsvLimits(), SeaConfig()) for _ in range(2)]
    ahead, plain = plants
    for k in range(30):
        if k % 3:
            ahead.prepare()
            if k % 3 == 2:
                ahead.prepare()  # a re-sent step prepares again: the same UAV
            assert np.array_equal(ahead.uav.position, plain.uav.position)  # the present UAV until advance()
        for plant in plants:
            plant.command(0, 0.5, 0.1)
            plant.advance()
        assert np.array_equal(ahead.uav.state, plain.uav.state)
        assert np.array_equal(ahead.uav.attitude, plain.uav.attitude) and np.array_equal(ahead.usv, plain.usv)
    assert np.linalg.norm(ahead.uav.position[:2] - np.asarray(UavConfig().start_xy)) > 0.1  # it flew


def test_an_autopilot_without_commands_stops_its_usv_until_the_next_one() -> None:
    plant = _plant(command_timeout_s=0.5)
    plant.command(0, 1.0, 0.0)
    plant.command(1, 1.0, 0.0)
    for _ in range(10):  # 0.5 s: USV 0 keeps its last command, USV 1 is commanded every step
        plant.advance([(0.0, 1, 1.0, 0.0)])
    assert not plant.stopped.any()
    x0 = plant.usv[0, 0]
    plant.advance([(0.0, 1, 1.0, 0.0)])  # 0.5 s after its last command: stopped from this step's start
    assert plant.stopped.tolist() == [True, False]
    assert plant.usv[0, 0] == x0 and plant.commands[0].tolist() == [0.0, 0.0]
    plant.advance([(0.5, 0, 0.8, 0.0), (0.0, 1, 1.0, 0.0)])  # a command halfway through the step
    assert not plant.stopped.any()
    assert plant.usv[0, 0] == pytest.approx(x0 + 0.8 * 0.025)
