"""The run core (hawkeye_sim.run_core) over a two-boat world (hawkeye_sim.world), every time given: when a step is
taken, who it waits for, what is refused, when it is re-sent, how a restarted node rejoins, how real time counts
stale commands and applies commands from their arrival, and how the run ends."""

from __future__ import annotations

import math

import pytest

from hawkeye_common.flight_plan import FlightPlanConfig
from hawkeye_common.usv import UsvLimits
from hawkeye_sim.plant import Plant, PlantConfig
from hawkeye_sim.run_core import AHEAD_OF_STEP, REJOIN_WAIT_S, RunCore, Waiting
from hawkeye_sim.sea import SeaConfig
from hawkeye_sim.uav import UavConfig
from hawkeye_sim.world import TOO_MANY_COMMANDS, SimConfig, World

DT = 0.05
STEP = 50_000_000
MS = 1_000_000
TIMEOUT = 2_000 * MS  # SimConfig's lockstep_timeout_s
REJOIN = round(REJOIN_WAIT_S * 1e9)


class _Run:
    """Two USVs, USV 1 at the origin heading east, USV 2 at (10, 0) heading north, the sea calm; the run's last step
    at `duration_s`. `sent` has (step, now) of each step sent, `finished` the times the run ended."""

    def __init__(self, duration_s: float = 0.2, pacing: str = "lockstep", observer: bool = False,
                 command_delay_s: float = 0.0, max_commands: int = 4) -> None:
        plant = Plant(PlantConfig(step_s=DT, usv_initial_poses=(0.0, 0.0, 0.0, 10.0, 0.0, math.pi / 2)), UavConfig(),
                      FlightPlanConfig(), UsvLimits(), SeaConfig())
        cfg = SimConfig(duration_s=duration_s, pacing=pacing, max_commands_per_step=max_commands)
        self.world = World(cfg, plant, command_delay_s)
        self.plant = plant
        self.sent: list[tuple[int, int]] = []
        self.finished = 0
        self.now = 0
        self.core = RunCore(self.world, lambda: self.sent.append((plant.k, self.now)), observer=observer,
                            on_finish=self._finish)

    def _finish(self) -> None:
        self.finished += 1

    def at(self, now_ns: int) -> _Run:
        self.now = now_ns
        return self

    def command(self, i: int, v: float, w: float = 0.0) -> str | None:
        return self.core.command(i, v, w, (v, w), self.now)

    def ack(self, i: int, v: float, w: float = 0.0, stamp_ns: int | None = None) -> str | None:
        return self.core.ack(i, self.plant.t_ns if stamp_ns is None else stamp_ns, (v, w), self.now)

    def answer(self, v: float = 1.0) -> None:
        for i in range(2):
            self.command(i, v)
            self.ack(i, v)


def test_a_lockstep_step_is_taken_once_every_usv_has_acked_it_with_the_cmd_vel_taken() -> None:
    r = _Run()
    r.core.start(0)
    assert r.sent == [(0, 0)]
    r.at(1 * MS).command(0, 1.0)
    r.ack(0, 1.0)
    r.command(1, 0.5)
    r.ack(1, 0.4)  # not the command it sent: that cmd_vel has not come
    assert r.plant.k == 0 and r.core.waiting() == Waiting((1,), False)
    r.at(2 * MS).command(1, 0.4)
    assert r.plant.k == 1 and r.sent == [(0, 0), (1, 2 * MS)]
    # Each hull held its command from the step's start: 1 m/s east, 0.4 m/s north.
    assert r.plant.usv[0] == pytest.approx([DT, 0.0, 0.0], abs=1e-12)
    assert r.plant.usv[1] == pytest.approx([10.0, 0.4 * DT, math.pi / 2], abs=1e-12)


def test_an_ack_of_an_earlier_step_answers_nothing_and_one_ahead_of_the_step_is_refused() -> None:
    r = _Run()
    r.core.start(0)
    r.answer()
    assert r.plant.k == 1
    r.command(0, 1.0)
    r.command(1, 1.0)
    assert r.ack(0, 1.0, stamp_ns=0) is None and r.ack(1, 1.0, stamp_ns=0) is None
    assert r.plant.k == 1  # the step before's answers again
    assert r.ack(0, 1.0, stamp_ns=2 * STEP) == AHEAD_OF_STEP
    assert r.core.observed(2 * STEP, 0) == AHEAD_OF_STEP
    r.ack(0, 1.0)
    assert r.plant.k == 1  # USV 2 has not answered step 1
    r.ack(1, 1.0)
    assert r.plant.k == 2


def test_with_an_observer_step_k_plus_1_waits_until_it_has_taken_step_k_minus_1() -> None:
    r = _Run(duration_s=1.0, observer=True)
    r.core.start(0)
    r.answer()
    assert r.plant.k == 1  # step 0 has no step before it
    r.answer()
    assert r.plant.k == 1 and r.core.waiting() == Waiting((), True)
    r.core.observed(0, 0)
    assert r.plant.k == 2
    r.core.observed(2 * STEP, 0)  # ahead of step 1's need: it covers step 2's too
    r.answer()
    r.answer()
    assert r.plant.k == 4
    r.answer()
    assert r.plant.k == 4


def test_the_last_step_ends_the_run_once_answered_and_observed_itself() -> None:
    r = _Run(duration_s=0.1, observer=True)
    r.core.start(0)
    r.answer()
    r.core.observed(0, 0)
    r.answer()
    assert r.plant.k == 2 and r.world.is_last and not r.core.done
    r.answer()
    r.core.observed(STEP, 0)
    assert not r.core.done  # the last step waits for the observer to take it, not only the one before
    r.core.observed(2 * STEP, 0)
    assert r.core.done and r.finished == 1 and r.plant.k == 2
    r.answer()
    assert r.core.check_timeout(10 * TIMEOUT) is None and r.finished == 1 and len(r.sent) == 3
    assert r.core.run_values(1.23456) == {"steps": 2, "sim_time_s": pytest.approx(0.1), "stale_commands": 0,
                                          "resent_steps": 0, "rejected_commands": 0, "pacing": "lockstep",
                                          "wall_time_s": 1.235}


def test_a_step_unanswered_for_the_timeout_is_re_sent_and_the_commands_count_afresh() -> None:
    r = _Run(max_commands=2)
    r.core.start(0)
    r.command(0, 1.0)
    r.ack(0, 1.0)
    assert r.command(1, 0.2) is None and r.command(1, 0.3) is None
    assert r.command(1, 0.4) == TOO_MANY_COMMANDS  # a third within the step
    assert r.core.check_timeout(TIMEOUT) is None  # not more than the timeout yet
    assert r.core.check_timeout(TIMEOUT + 1) == Waiting((1,), False)
    assert r.core.resends == 1 and r.sent == [(0, 0), (0, 0)] and r.core.sent_ns == TIMEOUT + 1
    assert r.core.check_timeout(2 * TIMEOUT) is None  # counted from the re-send
    assert r.command(1, 0.4) is None  # the re-sent step takes commands afresh
    r.ack(1, 0.4)
    assert r.plant.k == 1
    assert r.plant.usv[1] == pytest.approx([10.0, 0.4 * DT, math.pi / 2], abs=1e-12)


def test_a_restarted_node_has_the_waiting_step_re_sent_until_it_and_the_observer_have_taken_it() -> None:
    r = _Run(duration_s=1.0, observer=True)
    assert not r.core.rejoin(REJOIN)  # nothing to rejoin before the run starts
    r.core.start(0)
    r.answer()
    r.answer()
    r.core.observed(0, 0)
    assert r.plant.k == 2 and r.core.sent_ns == 0
    assert not r.core.rejoin(REJOIN - 1)  # the step has not waited long enough: a node announcing late, no restart
    assert r.core.rejoin(REJOIN)
    assert r.core.resends == 1 and r.sent[-1] == (2, 0) and r.core.sent_ns == REJOIN
    r.core.resend_for_rejoin(2 * REJOIN - 1)
    assert r.core.resends == 1
    r.core.resend_for_rejoin(2 * REJOIN)
    assert r.core.resends == 2 and r.core.sent_ns == 2 * REJOIN
    r.answer()
    r.core.observed(STEP, 0)
    assert r.plant.k == 2 and r.core.waiting() == Waiting((), True)  # answered, but the observer lacks step 2
    r.core.observed(2 * STEP, 0)
    assert r.plant.k == 3 and not r.core.rejoining
    r.core.resend_for_rejoin(10 * REJOIN)
    assert r.core.resends == 2  # past the rejoin, no more re-sends for it
    r.answer()
    assert r.plant.k == 4  # the observer works one step behind again


def test_in_real_time_steps_follow_the_clock_and_count_the_answers_that_did_not_come_as_stale() -> None:
    r = _Run(duration_s=0.3, pacing="realtime")
    r.core.start(0)
    r.answer()
    assert r.plant.k == 0 and r.sent == [(0, 0)]  # answers do not move real time
    r.core.tick(STEP - MS)  # the first tick takes the first step, even a little early
    assert r.plant.k == 1 and r.core.stale == 0
    r.core.tick(STEP + MS)
    assert r.plant.k == 1  # step 1 is not due yet
    r.command(0, 1.0)
    r.ack(0, 1.0)  # USV 2 does not answer step 1
    r.core.tick(2 * STEP)
    assert r.plant.k == 2 and r.core.stale == 1
    r.core.tick(4 * STEP + 1)  # a late tick catches up: two steps, neither answered
    assert r.plant.k == 4 and r.core.stale == 1 + 2 + 2
    assert r.core.check_timeout(10 * TIMEOUT) is None and not r.core.rejoin(10 * TIMEOUT)  # lockstep's only
    r.core.tick(100 * STEP)  # steps 4 and 5 unanswered, then the last, unanswered too, ends the run
    assert r.core.done and r.plant.k == 6 and r.finished == 1 and r.core.stale == 5 + 3 * 2
    assert r.core.run_values(0.0)["pacing"] == "realtime"


def test_in_real_time_a_command_acts_from_its_arrival_and_one_after_the_steps_time_waits_for_the_next() -> None:
    r = _Run(pacing="realtime")
    r.core.start(0)
    r.at(STEP // 4).command(0, 1.0)  # a quarter into step 0
    r.at(STEP + 1).command(1, 1.2)  # after step 0's time, before the tick that takes the step
    r.core.tick(STEP + 2)
    assert r.plant.usv[0] == pytest.approx([0.75 * DT, 0.0, 0.0], abs=1e-12)
    assert r.plant.usv[1] == pytest.approx([10.0, 0.0, math.pi / 2], abs=1e-12)
    r.core.tick(2 * STEP)  # step 1 was sent at STEP + 2: USV 2's command came before, so acts from its start
    assert r.plant.usv[1] == pytest.approx([10.0, 1.2 * DT, math.pi / 2], abs=1e-12)
    assert r.plant.usv[0] == pytest.approx([1.75 * DT, 0.0, 0.0], abs=1e-12)  # the command held


def test_in_lockstep_a_command_delay_has_each_command_act_that_much_later() -> None:
    r = _Run(duration_s=1.0, command_delay_s=1.5 * DT)
    r.core.start(0)
    r.answer(1.0)  # acts from halfway into step 1
    assert r.plant.usv[0, 0] == pytest.approx(0.0, abs=1e-12)
    r.answer(1.2)  # acts from halfway into step 2
    assert r.plant.usv[0, 0] == pytest.approx(0.5 * DT, abs=1e-12)
    r.answer(0.0)
    assert r.plant.usv[0, 0] == pytest.approx(0.5 * DT + 0.5 * DT + 1.2 * 0.5 * DT, abs=1e-12)


def test_nothing_moves_before_the_start_and_the_first_step_goes_out_once() -> None:
    r = _Run(pacing="realtime")
    r.core.tick(10 * STEP)
    r.answer()
    assert r.plant.k == 0 and r.sent == [] and r.core.check_timeout(10 * TIMEOUT) is None
    r.core.start(3 * STEP)
    r.core.start(4 * STEP)
    assert r.sent == [(0, 0)] and r.core.started_ns == 3 * STEP
    r.core.tick(4 * STEP)
    assert r.plant.k == 1 and r.core.stale == 0  # the answers given before the start count for step 0
    r.core.tick(5 * STEP)
    assert r.plant.k == 2 and r.core.stale == 2


def test_a_non_finite_command_answers_its_step_and_is_refused_by_the_plant() -> None:
    r = _Run()
    r.core.start(0)
    r.answer(1.0)
    r.command(0, math.inf)
    r.ack(0, math.inf)
    r.command(1, 1.0)
    r.ack(1, 1.0)
    assert r.plant.k == 2 and r.world.rejected == 1
    assert r.plant.usv[0] == pytest.approx([2 * DT, 0.0, 0.0], abs=1e-12)  # the command before kept
    assert r.core.run_values(0.0)["rejected_commands"] == 1


def test_a_command_delay_needs_lockstep_and_is_not_negative() -> None:
    plant = Plant(PlantConfig(), UavConfig(), FlightPlanConfig(), UsvLimits(), SeaConfig())
    with pytest.raises(ValueError, match="command delay"):
        World(SimConfig(pacing="realtime"), plant, 0.1)
    with pytest.raises(ValueError, match="command delay"):
        World(SimConfig(), plant, -0.1)
