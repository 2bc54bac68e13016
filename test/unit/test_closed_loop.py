"""Core-only closed loop of the scenarios (no ROS graph): UAV plant, unicycle (or Fossen) USVs, formation planner and
one fuzzy sliding-mode controller per USV, stepped in the sim node's order with ideal (ground-truth) sensing, judged
by hawkeye_eval.metrics as design.md "How results are judged" defines."""

from __future__ import annotations

from dataclasses import dataclass, replace
from pathlib import Path

import numpy as np
import pytest
import yaml

from conftest import scenario_config, scenario_sea
from hawkeye_control.baselines import ControlLawConfig, make_controller
from hawkeye_common.constants import G_MPS2
from hawkeye_common.flight_plan import FlightPlanConfig
from hawkeye_common.kinematics import wrap_angle
from hawkeye_common.usv import ControlPointConfig, UsvLimits, saturate
from hawkeye_control.fsmc import FsmcConfig
from hawkeye_control.prediction import LossConfig, PosePredictor
from hawkeye_control.wave_filter import WaveFilterConfig
from hawkeye_planner.apf import ApfConfig
from hawkeye_planner.formation import FormationConfig
from hawkeye_planner.planner import FormationPlanner, PlannerConfig
from hawkeye_sim.fossen import FossenUsvConfig, FossenUsvs
from hawkeye_sim.plant import make_uav
from hawkeye_sim.sea import RandomSea
from hawkeye_sim.uav import UavConfig
from hawkeye_sim.usv import step_drifting_unicycle
from hawkeye_eval import metrics

ROOT = Path(__file__).resolve().parents[2]
STEP_S = 0.05
DURATION_S = 60.0
HARSH = ROOT / "config" / "harsh.yaml"
HARSH_DURATION_S = float(yaml.safe_load(HARSH.read_text())["/sim"]["ros__parameters"]["duration_s"])
BAND_M = 0.005
# config/paper_ideal.yaml
LOOKAHEAD_M = 0.1
# The sim node integrates the UAV with 10 RK4 substeps per step; 2 keep this test fast and move the UAV state by
# less than 3e-8 (m, m/s, ...) over the 60 s run, far below every tolerance here (test_uav covers the integrator).
UAV_SUBSTEPS = 2
PAPER_FSMC = FsmcConfig(lambda1=1.0, lambda2=3.0, delta=3.0, alpha=10.0, omega=50000.0, r0=2.0, pi0=1.0)
INITIAL_POSES = np.array([[-20.0, -2.5, 0.0], [-20.0, 7.5, 0.0], [-20.0, -7.5, 0.0], [-20.0, 2.5, 0.0]])


@dataclass(frozen=True)
class Run:
    """Sampled run: t (K+1,) s, leader_xy (K+1, 2) m, usv (K+1, N, 3) [x, y, yaw], commands (K, N) and FSMC
    internals (K, N, 2) of the step starting at t[k]."""

    t: np.ndarray
    leader_xy: np.ndarray
    usv: np.ndarray
    v: np.ndarray
    w: np.ndarray
    saturated: np.ndarray
    S: np.ndarray
    R: np.ndarray
    Pi: np.ndarray


@dataclass(frozen=True)
class Scenario:
    fsmc: FsmcConfig = PAPER_FSMC
    planner: PlannerConfig = PlannerConfig()
    limits: UsvLimits = UsvLimits()
    point: ControlPointConfig = ControlPointConfig(LOOKAHEAD_M)
    plan: FlightPlanConfig = FlightPlanConfig()
    uav: UavConfig = UavConfig()
    fossen: FossenUsvConfig | None = None  # None: the kinematic plant
    loss: LossConfig = LossConfig()  # what a controller does while its USV is unseen
    wave: WaveFilterConfig = WaveFilterConfig()  # off


def _scenario(path: Path) -> Scenario:
    """The core's configs as the nodes would declare them from the params file `path`."""
    fossen = yaml.safe_load(path.read_text())["/sim"]["ros__parameters"].get("usv_dynamics") == "fossen"
    return Scenario(scenario_config(path, "/**/controller", FsmcConfig),
                    scenario_config(path, "/planner", PlannerConfig), scenario_config(path, "/sim", UsvLimits),
                    scenario_config(path, "/planner", ControlPointConfig),
                    scenario_config(path, "/sim", FlightPlanConfig, "flight_plan."),
                    scenario_config(path, "/sim", UavConfig, "uav."),
                    scenario_config(path, "/sim", FossenUsvConfig, "fossen.") if fossen else None,
                    scenario_config(path, "/**/controller", LossConfig),
                    scenario_config(path, "/**/controller", WaveFilterConfig, "wave_filter."))


def _simulate(duration_s: float, sea: RandomSea | None = None, law: ControlLawConfig | None = None,
              scenario: Scenario = Scenario(), attitude_acceleration: bool = False,
              unseen: tuple[float, float, tuple[int, ...]] | None = None) -> Run:
    """`attitude_acceleration`: the planner gets the UAV's acceleration as the planner node infers it from the
    reported attitude (Eq. 9, conversions.UavObservation), instead of the plant's true one.
    unseen = (t0, t1, USVs): the camera does not see those USVs (0-based) for t0 <= t < t1; planner and
    controllers then get NaN for them, as from the detector, and the controllers act on `scenario.loss`."""
    formation = FormationConfig()
    planner = FormationPlanner(scenario.planner, formation, ApfConfig(), scenario.plan, scenario.limits,
                               scenario.point)
    controllers = [make_controller(scenario.fsmc, law or ControlLawConfig(), scenario.limits,
                                   scenario.point.lookahead_m) for _ in range(formation.n_usv)]
    limits = scenario.limits
    uav = make_uav(scenario.uav, scenario.plan)
    boats = None if scenario.fossen is None else FossenUsvs(scenario.fossen, formation.n_usv)
    usv = INITIAL_POSES.copy()
    k_end = int(round(duration_s / STEP_S))
    n = len(usv)
    t = np.arange(k_end + 1) * STEP_S
    leader = np.empty((k_end + 1, 2))
    poses = np.empty((k_end + 1, n, 3))
    cmd = np.empty((k_end, n, 2))
    sat = np.empty((k_end, n), dtype=bool)
    internals = np.empty((3, k_end, n, 2))
    predictors = [PosePredictor(scenario.loss, scenario.wave) for _ in range(formation.n_usv)]
    for k in range(k_end + 1):
        leader[k], poses[k] = uav.position[:2], usv
        if k == k_end:
            break
        seen = usv.copy()
        if unseen is not None and unseen[0] <= k * STEP_S < unseen[1]:
            seen[list(unseen[2])] = np.nan
        # The sim publishes the state at t_k; planner and controllers answer; then the plant advances to t_k+1.
        roll, pitch, _ = uav.attitude
        acc = G_MPS2 * np.array([pitch, -roll]) if attitude_acceleration else uav.acceleration[:2]
        plan = planner.plan(uav.position[:2], uav.velocity[:2], acc, seen, STEP_S)
        intercepts = planner.intercepts(k * STEP_S, uav.position[:2], seen)
        for i, ctl in enumerate(controllers):
            pose = predictors[i].pose(seen[i] if np.all(np.isfinite(seen[i])) else None, STEP_S)
            if pose is None:  # the controller node commands a stop and holds its state
                cmd[k, i], sat[k, i], internals[:, k, i] = 0.0, False, np.nan
                continue
            # The controller node passes dt = 0 at its first stamp; step 0 saturates, which freezes the state anyway.
            # As the planner node: an unseen USV's feed-forward lacks the APF terms (its row is NaN).
            vel = plan.velocity[i] if np.all(np.isfinite(plan.velocity[i])) else plan.slot_velocity[i]
            out = ctl.step(STEP_S, pose, plan.point[i], vel, intercepts[i])
            v_cmd = predictors[i].compensated_speed(out.v, limits.v_min_mps, limits.v_max_mps,
                                                    saturated=out.saturated)
            predictors[i].commanded(v_cmd, out.w)
            cmd[k, i] = v_cmd, out.w
            sat[k, i] = out.saturated
            internals[:, k, i] = out.S, out.R, out.Pi
        v, w = saturate(cmd[k, :, 0], cmd[k, :, 1], limits)
        mid = (k + 0.5) * STEP_S
        if boats is None:
            drift = np.zeros((n, 2)) if sea is None else sea.velocity_disturbance(mid, usv[:, :2])
            usv = step_drifting_unicycle(usv, v, w, STEP_S, drift)
        else:  # the sim node's Fossen step
            usv = boats.step_in_sea(sea, k * STEP_S, usv, v, w, STEP_S)
        uav.step(k * STEP_S, STEP_S, UAV_SUBSTEPS)
    return Run(t, leader, poses, cmd[..., 0], cmd[..., 1], sat, *internals)


@pytest.fixture(scope="module")
def paper_run() -> Run:
    return _simulate(DURATION_S)


def test_paper_scenario_converges_within_band(paper_run: Run) -> None:
    slots = FormationConfig().slots
    errors = metrics.formation_errors(paper_run.leader_xy, paper_run.usv[..., :2], slots)
    t_c = metrics.convergence_time(paper_run.t, errors, BAND_M)
    assert t_c is not None and t_c <= 32.59, f"convergence to +/-{BAND_M} m at {t_c} s (paper: 32.59 s)"
    assert metrics.steady_state_max_error(paper_run.t, errors) <= 0.002
    bound = metrics.physical_bound(paper_run.t, paper_run.leader_xy, slots, INITIAL_POSES[:, :2], 1.5)
    assert np.all(np.isfinite(bound))
    assert t_c >= float(np.max(bound)), f"converged at {t_c} s, faster than the physical bound {bound} s"


def test_paper_scenario_is_safe_and_within_limits(paper_run: Run) -> None:
    assert metrics.min_separation(paper_run.usv[..., :2]) >= 2.0
    assert np.all((paper_run.v >= 0.0) & (paper_run.v <= 1.5))
    assert np.all(np.abs(paper_run.w) <= 10.0)
    # Far from the slots the commands saturate; once in formation they must not (anti-windup is then released).
    assert np.all(paper_run.saturated[0])
    assert not np.any(paper_run.saturated[paper_run.t[:-1] >= 40.0])
    # In formation w must not chatter (the sampled terminal term would, unlimited: 1.7 rad/s per step).
    assert metrics.chattering(paper_run.w[paper_run.t[:-1] >= 40.0]) <= 0.1
    c = PAPER_FSMC
    assert np.all((paper_run.R >= c.r_min) & (paper_run.R <= c.r_max))
    assert np.all((paper_run.Pi >= c.pi_min) & (paper_run.Pi <= c.pi_max))


def test_run_is_bit_for_bit_deterministic(paper_run: Run) -> None:
    # A second, independent run must reproduce every sample exactly: nothing depends on hidden state or randomness.
    again = _simulate(DURATION_S)
    for name in ("t", "leader_xy", "usv", "v", "w", "saturated", "S", "R", "Pi"):
        np.testing.assert_array_equal(getattr(again, name), getattr(paper_run, name), err_msg=name)


def test_paper_scenario_with_the_rigid_body_uav_converges(paper_run: Run) -> None:
    """`uav.model: rigid_body`: the Eq. (8) quadrotor flies the integrator model's path, so the formation converges
    as in the paper scenario. The planner infers the UAV's acceleration from its attitude, as the planner node does;
    the rigid body's attitude also holds the tilt that balances the drag (0.012 rad at 1 m/s), which it misreads
    as 0.12 m/s^2."""
    run = _simulate(DURATION_S, scenario=Scenario(uav=UavConfig(model="rigid_body")), attitude_acceleration=True)
    np.testing.assert_allclose(run.leader_xy, paper_run.leader_xy, rtol=0, atol=1e-6)
    slots = FormationConfig().slots
    errors = metrics.formation_errors(run.leader_xy, run.usv[..., :2], slots)
    t_c = metrics.convergence_time(run.t, errors, BAND_M)
    assert t_c is not None and t_c <= 32.59, f"convergence to +/-{BAND_M} m at {t_c} s (paper: 32.59 s)"
    assert metrics.steady_state_max_error(run.t, errors) <= 0.002
    assert metrics.min_separation(run.usv[..., :2]) >= 2.0


def test_random_sea_keeps_the_formation_within_2_cm() -> None:
    """config/paper_waves_ideal.yaml in the core: a JONSWAP sea (H_s 0.5 m, T_p 3 s) as a 0.1 m/s velocity
    disturbance of the kinematic plant (issue 4: steady-state max error <= 0.02 m with ideal sensing)."""
    sea = RandomSea(scenario_sea(ROOT / "config" / "paper_waves_ideal.yaml"))
    run = _simulate(DURATION_S, sea)
    errors = metrics.formation_errors(run.leader_xy, run.usv[..., :2], FormationConfig().slots)
    assert metrics.steady_state_max_error(run.t, errors) <= 0.02
    assert metrics.convergence_time(run.t, errors, 0.05) is not None
    assert metrics.min_separation(run.usv[..., :2]) >= 2.0


def test_under_waves_the_fuzzy_adaptive_smc_beats_both_baselines() -> None:
    """Issue 4's comparison in the core: same sea and seed, same limits; steady-state max error."""
    sea_cfg = scenario_sea(ROOT / "config" / "paper_waves_ideal.yaml")
    slots = FormationConfig().slots
    errors = {}
    for law in ("fsmc", "smc", "p"):
        run = _simulate(DURATION_S, RandomSea(sea_cfg), law=ControlLawConfig(law=law))
        e = metrics.formation_errors(run.leader_xy, run.usv[..., :2], slots)
        errors[law] = metrics.steady_state_max_error(run.t, e)
    assert errors["fsmc"] < errors["smc"] and errors["fsmc"] < errors["p"], errors


def _harsh_run(scenario: Scenario) -> Run:
    return _simulate(HARSH_DURATION_S, RandomSea(scenario_sea(HARSH)), scenario=scenario,
                     attitude_acceleration=scenario.uav.model == "rigid_body")


@pytest.fixture(scope="module")
def harsh_run() -> Run:
    return _harsh_run(_scenario(HARSH))


def test_harsh_dynamics_hold_the_formation_in_waves_and_current(harsh_run: Run) -> None:
    """config/harsh.yaml's plants and outer loop in the core, ideal sensing: the rigid-body UAV, and the Otter (Fossen
    3-DOF, thrusters, autopilot) in an H_s 0.3 m sea and a turning current, on a gentle sine, the controllers acting
    on wave-filtered positions, for the scenario's 90 s. The formation holds within 0.23 m: the waves alone move a
    hull that holds the path exactly by 0.21 m, 0.17 m of it across the path, where it has no thrust, and wave
    groups by 0.20 m more (benchmarks/harsh_floor.py; docs/design-notes.md "Harsh scenario")."""
    scenario = _scenario(HARSH)
    assert scenario.fossen is not None
    run = harsh_run
    errors = metrics.formation_errors(run.leader_xy, run.usv[..., :2], FormationConfig().slots)
    assert metrics.steady_state_max_error(run.t, errors) <= 0.23
    assert metrics.steady_state_rms_error(run.t, errors) <= 0.07
    assert metrics.min_separation(run.usv[..., :2]) >= 2.0
    # The turn-rate limit binds now and then, but the hulls never turn round: headings stay near the UAV's course.
    course = np.arctan2(*np.gradient(run.leader_xy, STEP_S, axis=0)[:, ::-1].T)
    late = run.t >= 40.0
    assert np.max(np.abs(wrap_angle(run.usv[late][..., 2] - course[late, None]))) <= 0.4


def _along_heading_wave_rms(run: Run) -> float:
    """RMS (m) over the last 20 s of the formation error along each hull's heading, less its 4 s moving average:
    the part at the waves' periods."""
    e = metrics.formation_errors(run.leader_xy, run.usv[..., :2], FormationConfig().slots)
    yaw = run.usv[..., 2]
    along = np.cos(yaw) * e[..., 0] + np.sin(yaw) * e[..., 1]
    n = int(round(4.0 / STEP_S))
    average = np.apply_along_axis(lambda a: np.convolve(a, np.ones(n) / n, mode="same"), 0, along)
    late = (run.t >= run.t[-1] - 20.0) & (run.t <= run.t[-1] - n * STEP_S / 2)  # where the average is whole
    return float(np.sqrt(np.mean((along - average)[late] ** 2)))


def test_in_harsh_the_surge_compensation_takes_wave_motion_along_the_heading_away(harsh_run: Run) -> None:
    """Along its heading the Otter has thrust: harsh's surge compensation (0.8 of the wave filter's predicted wave
    velocity off the speed command) takes at least a fifth of the error at the waves' periods away there (measured:
    0.048 to 0.033 m RMS, a third)."""
    base = _scenario(HARSH)
    assert base.wave.surge_compensation > 0.0
    without = _harsh_run(replace(base, wave=replace(base.wave, surge_compensation=0.0)))
    assert _along_heading_wave_rms(harsh_run) <= 0.8 * _along_heading_wave_rms(without)


def test_in_harsh_the_wave_filter_lowers_the_steady_state_error() -> None:
    """Acting on the camera's raw positions, the controllers chase the first-order wave motion through a hull that
    lags it, and add to it; on the wave filter's low-frequency positions they do not (two seas, 90 s each)."""
    path = HARSH
    base = _scenario(path)
    assert base.wave.enabled
    results = {True: [], False: []}
    for seed in (1, 2):
        for wave in (base.wave, WaveFilterConfig()):
            run = _simulate(HARSH_DURATION_S, RandomSea(replace(scenario_sea(path), seed=seed)),
                            scenario=replace(base, wave=wave), attitude_acceleration=True)
            errors = metrics.formation_errors(run.leader_xy, run.usv[..., :2], FormationConfig().slots)
            results[wave.enabled].append(metrics.steady_state_max_error(run.t, errors))
    assert np.mean(results[True]) <= 0.85 * np.mean(results[False]), results


def test_harsh_crab_compensation_must_follow_the_crab_angle_round_the_sine() -> None:
    """In a cross current the hull crabs; the look-ahead point then sits on its reference with the centre
    l sin(beta) to the side, unless the planner turns the reference by the filtered crab angle. On harsh's sine the
    path turns by +/-0.46 rad every 31 s and beta with it (0 to 0.09 rad in the 0.11 m/s current): a 5 s filter lags
    it by 45 degrees and leaves almost all the error, the configured 1 s one follows it."""
    path = HARSH
    base = _scenario(path)
    calm_current = RandomSea(replace(scenario_sea(path), spectrum="none"))
    results = {}
    for tau in (0.0, 5.0, base.planner.crab_time_constant_s):
        scenario = replace(base, planner=replace(base.planner, crab_time_constant_s=tau))
        run = _simulate(HARSH_DURATION_S, calm_current, scenario=scenario, attitude_acceleration=True)
        errors = metrics.formation_errors(run.leader_xy, run.usv[..., :2], FormationConfig().slots)
        results[tau] = metrics.steady_state_max_error(run.t, errors)
    assert results[0.0] >= 0.04 and results[5.0] >= 0.04, results
    assert results[base.planner.crab_time_constant_s] <= 0.5 * min(results[0.0], results[5.0]), results


@pytest.mark.parametrize("horizon_s", [0.0, 5.0])
def test_a_usv_unseen_for_3_s_in_formation_holds_or_sails_on_its_prediction(horizon_s: float) -> None:
    """USV 2 unseen for 3.3 s in formation under waves (a footbridge crossing): holding stops it while its slot
    moves on at about 1 m/s, 3.4 m behind when seen again and back within 2 cm 7 s later; sailing on its
    dead-reckoned pose it stays within 6 cm (what dead reckoning misses is the sea's drift). Either way the
    formation is within 2 cm by the end and nobody collides."""
    sea = RandomSea(scenario_sea(ROOT / "config" / "paper_waves_ideal.yaml"))
    run = _simulate(50.0, sea, scenario=Scenario(loss=LossConfig(predict_horizon_s=horizon_s)),
                    unseen=(38.1, 41.4, (1,)))
    errors = np.linalg.norm(metrics.formation_errors(run.leader_xy, run.usv[..., :2], FormationConfig().slots),
                            axis=2)
    during = errors[(run.t >= 38.1) & (run.t <= 41.5), 1]
    if horizon_s == 0.0:
        assert during.max() > 2.5
    else:
        assert during.max() < 0.15
    assert errors[run.t >= 49.0].max() < 0.02
    assert metrics.min_separation(run.usv[..., :2]) >= 2.0
