"""The scenarios' closed loop through the in-process mode (hawkeye_tools.in_process): the nodes' own stages and the
sim's plant, stepped in lockstep in one process, with ideal sensing unless a test says otherwise, judged by
hawkeye_eval.metrics as docs/design.md, "How results are judged" defines. The graph gives the same results exactly
(test/launch/test_in_process.py)."""

from __future__ import annotations

from collections.abc import Callable, Mapping
from pathlib import Path
from typing import Any

import numpy as np
import pytest
import yaml

from hawkeye_common import conversions as cv
from hawkeye_common import topics
from hawkeye_eval import metrics
from hawkeye_eval.evaluate import RunRecord
from hawkeye_tools.bringup.plan import paced_in_process
from hawkeye_tools.in_process import run_in_process
from hawkeye_tools.links import Links

ROOT = Path(__file__).resolve().parents[2]
CONFIG = ROOT / "config"
HARSH = CONFIG / "harsh.yaml"
SLOTS = np.array([[-5.0, -5.0], [-10.0, 10.0], [-10.0, -10.0], [-5.0, 5.0]])
START = np.array([[-20.0, -2.5], [-20.0, 7.5], [-20.0, -7.5], [-20.0, 2.5]])
BAND_M = 0.005
IDEAL = {"/bringup": {"perception": "ideal"}}


def _run(name: str, overrides: Mapping[str, Mapping[str, Any]] | None = None,
         tap: Callable[[str, Any], Any] | None = None) -> RunRecord:
    """The record of scenario config/<name> in process, with ideal sensing and `overrides` (section -> params)."""
    sections = {**IDEAL, **(overrides or {})}
    return run_in_process(CONFIG / name, sections, tap=tap).record


def _errors(run: RunRecord) -> np.ndarray:
    return metrics.formation_errors(run.leader_xy, run.usv[..., :2], SLOTS)


class _Internals:
    """A tap that keeps the controllers' sliding surfaces and gains: key ("S", "R", "Pi") -> {(USV, stamp): xy}."""

    def __init__(self) -> None:
        self.topics = {f"/{topics.controller_state(i + 1, key)}": (key, i)
                       for key in topics.CONTROLLER_STATE for i in range(4)}
        self.values: dict[str, dict[tuple[int, int], tuple[float, float]]] = {k: {} for k in topics.CONTROLLER_STATE}

    def __call__(self, topic: str, msg: Any) -> Any:
        if topic in self.topics:
            key, i = self.topics[topic]
            self.values[key][(i, cv.to_ns(msg.header.stamp))] = (msg.vector.x, msg.vector.y)
        return msg

    def array(self, key: str) -> np.ndarray:
        return np.array(list(self.values[key].values()))


@pytest.fixture(scope="module")
def paper() -> tuple[RunRecord, _Internals]:
    internals = _Internals()
    return _run("paper_ideal.yaml", tap=internals), internals


def test_paper_scenario_converges_within_band(paper) -> None:
    run, _ = paper
    errors = _errors(run)
    t_c = metrics.convergence_time(run.t, errors, BAND_M)
    assert t_c is not None and t_c <= 32.59, f"convergence to +/-{BAND_M} m at {t_c} s (paper: 32.59 s)"
    assert metrics.steady_state_max_error(run.t, errors) <= 0.002
    bound = metrics.physical_bound(run.t, run.leader_xy, SLOTS, START, 1.5)
    assert np.all(np.isfinite(bound))
    assert t_c >= float(np.max(bound)), f"converged at {t_c} s, faster than the physical bound {bound} s"


def test_paper_scenario_is_safe_and_within_limits(paper) -> None:
    run, internals = paper
    assert metrics.min_separation(run.usv[..., :2]) >= 2.0
    assert np.all((run.v >= 0.0) & (run.v <= 1.5))
    assert np.all(np.abs(run.w) <= 10.0)
    # Far from the slots every USV approaches at full speed (its control point at v_max); once in formation no
    # command is at a limit.
    assert np.all(np.median(run.v[run.t < 10.0], axis=0) >= 0.99 * 1.5)
    late = run.t >= 40.0
    assert metrics.saturation_fraction(run.v[late], run.w[late], (0.0, 1.5), (-10.0, 10.0)) == 0.0
    # In formation w must not chatter (the sampled terminal term would, unlimited: 1.7 rad/s per step).
    assert metrics.chattering(run.w[late]) <= 0.1
    r, pi = internals.array("R"), internals.array("Pi")
    assert len(r) == len(pi) == 4 * len(run.t)
    assert np.all((r >= 0.1) & (r <= 5.0)) and np.all((pi >= 0.05) & (pi <= 5.0))  # r_min..r_max, pi_min..pi_max


def test_run_is_bit_for_bit_deterministic(paper) -> None:
    # A second, independent run must reproduce every sample exactly: nothing depends on hidden state or randomness.
    run, _ = paper
    again = _run("paper_ideal.yaml", {"/sim": {"duration_s": 20.0}})
    k = len(again.t)
    assert k == 401
    for name in ("t", "leader_xy", "usv", "est", "v", "w"):
        np.testing.assert_array_equal(getattr(again, name), getattr(run, name)[:k], err_msg=name)


@pytest.mark.slow
def test_paper_scenario_with_the_rigid_body_uav_converges(paper) -> None:
    """`uav.model: rigid_body`: the Eq. (8) quadrotor flies the integrator model's path, so the formation converges
    as in the paper scenario. The planner infers the UAV's acceleration from its attitude, which also holds the tilt
    that balances the drag (0.012 rad at 1 m/s): it misreads that as 0.12 m/s^2."""
    run = _run("paper_ideal.yaml", {"/sim": {"uav.model": "rigid_body"}})
    np.testing.assert_allclose(run.leader_xy, paper[0].leader_xy, rtol=0, atol=1e-6)
    errors = _errors(run)
    t_c = metrics.convergence_time(run.t, errors, BAND_M)
    assert t_c is not None and t_c <= 32.59, f"convergence to +/-{BAND_M} m at {t_c} s (paper: 32.59 s)"
    assert metrics.steady_state_max_error(run.t, errors) <= 0.002
    assert metrics.min_separation(run.usv[..., :2]) >= 2.0


def test_random_sea_keeps_the_formation_within_2_cm() -> None:
    """config/paper_waves_ideal.yaml: a JONSWAP sea (H_s 0.5 m, T_p 3 s) as a 0.1 m/s velocity disturbance of the
    kinematic plant; the goal is a steady-state maximum error of 0.02 m with ideal sensing."""
    run = _run("paper_waves_ideal.yaml")
    errors = _errors(run)
    assert metrics.steady_state_max_error(run.t, errors) <= 0.02
    assert metrics.convergence_time(run.t, errors, 0.05) is not None
    assert metrics.min_separation(run.usv[..., :2]) >= 2.0


@pytest.mark.slow
def test_under_waves_the_fuzzy_adaptive_smc_beats_both_baselines() -> None:
    """The controller comparison's claim: same sea and seed, same limits; steady-state max error."""
    errors = {law: metrics.steady_state_max_error(run.t, _errors(run))
              for law, run in ((law, _run("paper_waves_ideal.yaml", {"/**/controller": {"law": law}}))
                               for law in ("fsmc", "smc", "p"))}
    assert errors["fsmc"] < errors["smc"] and errors["fsmc"] < errors["p"], errors


def _harsh(overrides: Mapping[str, Mapping[str, Any]] | None = None) -> RunRecord:
    return _run(HARSH.name, overrides)


@pytest.fixture(scope="module")
def harsh_run() -> RunRecord:
    return _harsh()


@pytest.mark.slow
def test_harsh_dynamics_hold_the_formation_in_waves_and_current(harsh_run: RunRecord) -> None:
    """config/harsh.yaml with ideal sensing: the rigid-body UAV, and the Otter (Fossen 3-DOF, thrusters, autopilot)
    in an H_s 0.3 m sea and a turning current, on a gentle sine, the controllers acting on wave-filtered positions,
    for the scenario's 90 s. The formation holds within 0.23 m: the waves alone move a hull that holds the path
    exactly by 0.21 m, 0.17 m of it across the path, where it has no thrust, and wave groups by 0.20 m more
    (docs/experiments/scripts/harsh_floor.py; docs/experiments/harsh.md, "What limits the error: the waves' own
    motion")."""
    run = harsh_run
    assert yaml.safe_load(HARSH.read_text())["/sim"]["ros__parameters"]["usv_dynamics"] == "fossen"
    errors = _errors(run)
    assert metrics.steady_state_max_error(run.t, errors) <= 0.23
    assert metrics.steady_state_rms_error(run.t, errors) <= 0.07
    assert metrics.min_separation(run.usv[..., :2]) >= 2.0
    # The turn-rate limit binds now and then, but the hulls never turn round: headings stay near the UAV's course.
    course = np.arctan2(*np.gradient(run.leader_xy, run.t, axis=0)[:, ::-1].T)
    late = run.t >= 40.0
    assert np.max(np.abs(np.angle(np.exp(1j * (run.usv[late][..., 2] - course[late, None]))))) <= 0.4


def _along_heading_wave_rms(run: RunRecord) -> float:
    """RMS (m) over the last 20 s of the formation error along each hull's heading, less its 4 s moving average:
    the part at the waves' periods."""
    e, yaw = _errors(run), run.usv[..., 2]
    along = np.cos(yaw) * e[..., 0] + np.sin(yaw) * e[..., 1]
    step_s = float(run.t[1] - run.t[0])
    n = int(round(4.0 / step_s))
    average = np.apply_along_axis(lambda a: np.convolve(a, np.ones(n) / n, mode="same"), 0, along)
    late = (run.t >= run.t[-1] - 20.0) & (run.t <= run.t[-1] - n * step_s / 2)  # where the average is whole
    return float(np.sqrt(np.mean((along - average)[late] ** 2)))


@pytest.mark.slow
def test_in_harsh_the_surge_compensation_takes_wave_motion_along_the_heading_away(harsh_run: RunRecord) -> None:
    """Along its heading the Otter has thrust: harsh's surge compensation (0.8 of the wave filter's predicted wave
    velocity off the speed command) takes at least a fifth of the error at the waves' periods away there (measured:
    0.048 to 0.033 m RMS, a third)."""
    controller = yaml.safe_load(HARSH.read_text())["/**/controller"]["ros__parameters"]
    assert controller["wave_filter.surge_compensation"] > 0.0
    without = _harsh({"/**/controller": {"wave_filter.surge_compensation": 0.0}})
    assert _along_heading_wave_rms(harsh_run) <= 0.8 * _along_heading_wave_rms(without)


@pytest.mark.slow
def test_in_harsh_the_wave_filter_lowers_the_steady_state_error(harsh_run: RunRecord) -> None:
    """Acting on the camera's raw positions, the controllers chase the first-order wave motion through a hull that
    lags it, and add to it; on the wave filter's low-frequency positions they do not (two seas, 90 s each)."""
    results: dict[bool, list[float]] = {True: [], False: []}
    for seed in (1, 2):
        for filtered in (True, False):
            overrides: dict[str, dict[str, Any]] = {"/**": {"sea.seed": seed}}
            if not filtered:
                overrides["/**/controller"] = {"wave_filter.peak_period_s": 0.0}
            run = harsh_run if (seed, filtered) == (1, True) else _harsh(overrides)
            results[filtered].append(metrics.steady_state_max_error(run.t, _errors(run)))
    assert np.mean(results[True]) <= 0.85 * np.mean(results[False]), results


@pytest.mark.slow
def test_harsh_crab_compensation_must_follow_the_crab_angle_round_the_sine() -> None:
    """In a cross current the hull crabs; the look-ahead point then sits on its reference with the centre
    l sin(beta) to the side, unless the planner turns the reference by the filtered crab angle. On harsh's sine the
    path turns by +/-0.46 rad every 31 s and beta with it (0 to 0.09 rad in the 0.11 m/s current): a 5 s filter lags
    it by 45 degrees and leaves almost all the error, the configured 1 s one follows it."""
    configured = yaml.safe_load(HARSH.read_text())["/planner"]["ros__parameters"]["crab_time_constant_s"]
    results = {}
    for tau in (0.0, 5.0, configured):
        run = _harsh({"/**": {"sea.spectrum": "none"}, "/planner": {"crab_time_constant_s": tau}})
        results[tau] = metrics.steady_state_max_error(run.t, _errors(run))
    assert results[0.0] >= 0.04 and results[5.0] >= 0.04, results
    assert results[configured] <= 0.5 * min(results[0.0], results[5.0]), results


class _Hidden:
    """A tap that reports USV `usv` (0-based) "not seen" for t0 <= t < t1, as the detector does under a bridge."""

    def __init__(self, usv: int, t0: float, t1: float) -> None:
        self.topic, self.t0, self.t1 = f"/{topics.pose(usv + 1)}", t0, t1

    def __call__(self, topic: str, msg: Any) -> Any:
        stamp = cv.pose_fields(msg)[0] if topic == self.topic else None  # the detector's report or its CDR
        if stamp is not None and self.t0 <= stamp * 1e-9 < self.t1:
            return cv.pose_stamped(stamp, None)
        return msg


@pytest.mark.parametrize("horizon_s", [0.0, 5.0])
def test_a_usv_unseen_for_3_s_in_formation_holds_or_sails_on_its_prediction(horizon_s: float) -> None:
    """USV 2 unseen for 3.3 s in formation under waves (a footbridge crossing): holding stops it while its slot
    moves on at about 1 m/s, 3.4 m behind when seen again and back within 2 cm 7 s later; sailing on its
    dead-reckoned pose it stays within 6 cm (what dead reckoning misses is the sea's drift). Either way the
    formation is within 2 cm by the end and nobody collides."""
    run = _run("paper_waves_ideal.yaml", {"/sim": {"duration_s": 50.0},
                                          "/**/controller": {"predict_horizon_s": horizon_s}},
               tap=_Hidden(1, 38.1, 41.4))
    assert np.all(np.isnan(run.est[(run.t >= 38.1) & (run.t < 41.4), 1]))
    errors = np.linalg.norm(_errors(run), axis=2)
    during = errors[(run.t >= 38.1) & (run.t <= 41.5), 1]
    if horizon_s == 0.0:
        assert during.max() > 2.5
    else:
        assert during.max() < 0.15
    assert errors[run.t >= 49.0].max() < 0.02
    assert metrics.min_separation(run.usv[..., :2]) >= 2.0


@pytest.mark.parametrize("compensate", [True, False])
def test_commands_that_reach_the_hulls_late_need_the_latency_compensated(compensate: bool) -> None:
    """Every command acting 35 ms (0.7 of a step) after its frame, as in real time with the camera: controllers that
    act on where their command will find the hull converge as in lockstep; without that, the law overshoots."""
    delay = 0.035
    controllers = {"/**/controller": {"compensate_latency": compensate, "command_delay_s": delay}}
    run = run_in_process(CONFIG / "paper_ideal.yaml", {**IDEAL, **controllers}, command_delay_s=delay).record
    err = _errors(run)
    steady = metrics.steady_state_max_error(run.t, err)
    if compensate:
        assert metrics.convergence_time(run.t, err, BAND_M) is not None and steady < 0.003
    else:
        assert steady > 0.02


def test_commands_several_frames_late_are_followed_each_from_its_arrival() -> None:
    """Every command acting 120 ms (2.4 steps) after its frame, as on a loaded machine in real time: two commands
    are still on their way at each frame. Predicted on the last command alone the loop diverged (47 m); on each
    command from its arrival, the reference moved on under the formation's acceleration and jerk, the formation
    holds within 6 mm (measured: 4.1 mm; 9.6 mm at constant velocity)."""
    delay = 0.12
    controllers = {"/**/controller": {"compensate_latency": True, "command_delay_s": delay}}
    run = run_in_process(CONFIG / "paper_ideal.yaml", {**IDEAL, **controllers}, command_delay_s=delay).record
    assert metrics.steady_state_max_error(run.t, _errors(run)) < 0.006
    assert metrics.min_separation(run.usv[..., :2]) >= 2.0


@pytest.mark.parametrize("name,duration_s", [("paper_ideal.yaml", 20.0), ("paper.yaml", 6.0)])
def test_links_that_delay_and_lose_nothing_give_the_lockstep_results(name: str, duration_s: float) -> None:
    """In virtual real time over prompt, lossless links every stage gets each frame whole when the sim publishes
    it, as in lockstep: the same run, to the bit (the camera's frames included)."""
    overrides = {"/sim": {"duration_s": duration_s}}
    lockstep = run_in_process(CONFIG / name, overrides).metrics
    linked = run_in_process(CONFIG / name, overrides, links=Links())
    differ = {k for k in lockstep if lockstep[k] != linked.metrics[k]}
    assert differ == {"stepping_wall_time_s", "pacing"}, differ
    assert all(what["answers"]["whole"] == what["answers"]["frames"] for what in linked.inputs.values())


@pytest.mark.slow
def test_over_a_late_lossy_radio_the_formation_holds_and_the_run_is_its_seeds() -> None:
    """Every pose report and reference 100 +/- 25 ms late and 30 % of them lost on their way to the controllers:
    in real time's settings the controllers answer each frame with what came, again when the rest comes late, and
    blind when nothing came; the formation is within 2 cm by 1.3 times its bound and holds there (measured: 7.2 mm).
    The same seed gives the same run."""
    path = CONFIG / "paper_ideal.yaml"
    overrides = paced_in_process("realtime")
    first = run_in_process(path, overrides, links=Links.radio(100, 25, 30, 3), log_level="error")
    m = first.metrics
    assert m["convergence_times_s"]["0.02"] <= 1.3 * m["physical_bound_s"]
    assert m["steady_state_max_error_m"] < 0.02 and m["min_separation_m"] >= 2.0
    answers = first.inputs["/usv_2/controller"]["answers"]
    assert answers["partial"] > 0 and answers["corrected"] > 0 and answers["blind"] > 0
    again = run_in_process(path, overrides, links=Links.radio(100, 25, 30, 3), log_level="error")
    assert again.metrics == {**m, "stepping_wall_time_s": again.metrics["stepping_wall_time_s"]}
    assert again.inputs == first.inputs
