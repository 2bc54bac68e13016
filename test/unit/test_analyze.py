"""Offline analysis: a synthetic bag with known trajectories, and agreement with the launcher's live metrics on the
recorded paper run."""

from __future__ import annotations

import json
import math
import os
from pathlib import Path

import numpy as np
import pytest
from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus, KeyValue
from geometry_msgs.msg import TwistStamped
from rclpy.serialization import serialize_message

from hawkeye_common import conversions as cv
from hawkeye_common import topics
from hawkeye_common.diagnostics import RUN_COMPLETE
from hawkeye_common.topics import CONTROLLER_STATE
from hawkeye_common.scene import CameraConfig
from hawkeye_eval.analyze import analyze, main
from hawkeye_eval.plots import PLOTS
from hawkeye_eval.recorded_run import read_run
from hawkeye_bag.writer import BagWriter
from hawkeye_eval.evaluate import RunRecord, summarize

os.environ.setdefault("ROS_AUTOMATIC_DISCOVERY_RANGE", "LOCALHOST")

DT_NS = 1_000_000_000  # 1 s steps: a 30 s run leaves the 20 s tail convergence needs
K = 31  # steps 0..30
SLOTS = np.array([[-5.0, -5.0], [-10.0, 10.0]])
UAV_Z_M, UAV_YAW = 20.0, 0.3
V_LIMITS, W_LIMITS = (0.0, 1.5), (-10.0, 10.0)
REPORT = {"steps": str(K - 1), "sim_time_s": str((K - 1) * DT_NS * 1e-9), "stale_commands": "2",
          "resent_steps": "1", "rejected_commands": "0", "pacing": "lockstep", "wall_time_s": "3.25"}


def _truth() -> dict[str, np.ndarray]:
    """Known run: the leader moves straight, each USV converges exponentially onto its slot."""
    t = np.arange(K) * DT_NS * 1e-9
    leader = np.column_stack([1.0 + 0.8 * t, -2.0 + 0.3 * t])
    e0 = np.array([[0.4, -0.3], [-0.2, 0.5]])
    xy = leader[:, None, :] + SLOTS + e0 * np.exp(-t / 1.5)[:, None, None]
    yaw = np.column_stack([0.1 + 0.05 * t, -0.04 * t])
    usv = np.concatenate([xy, yaw[:, :, None]], axis=2)
    est = usv + np.array([0.01, -0.02, 0.003])
    est[7, 1] = np.nan  # USV 2 not seen at step 7
    v = np.column_stack([np.linspace(0.2, 1.5, K), np.full(K, 0.7)])  # USV 1 ends at the speed limit
    w = np.column_stack([np.sin(0.3 * t), np.full(K, -10.0)])  # USV 2 always at the yaw-rate limit
    v[3, 0] = w[3, 0] = np.nan  # USV 1 did not answer step 3
    # Controller internals per (step, USV, world axis); none published where a USV was not seen.
    axis = np.array([1.0, -0.5])
    state = {"S": (xy - leader[:, None, :] - SLOTS) * axis,
             "R": 2.0 - 0.01 * t[:, None, None] * axis + np.zeros((K, 2, 2)),
             "Pi": 1.0 + 0.002 * t[:, None, None] * np.array([[1.0], [2.0]]) + np.zeros((K, 2, 2))}
    for rows in state.values():
        rows[7, 1] = np.nan
    return {"t": t, "leader": leader, "usv": usv, "est": est, "v": v, "w": w, "state": state}


def controller_state_topic(i: int, key: str) -> str:
    return "/" + topics.controller_state(i, key)


def _odom(stamp: int, child: str, x: float, y: float, z: float, yaw: float) -> bytes:
    return serialize_message(cv.odometry(stamp, child, np.array([x, y, z]), (0.0, 0.0, yaw), np.zeros(3),
                                         np.zeros(3)))


def _write_bag(path: Path, d: dict[str, np.ndarray], scenario: Path | None = None, cut: int | None = None) -> None:
    """The run of `d` as the recorder records it; `cut`: only its steps before that one, then that step's UAV
    odometry and USV 1's ground truth, and no run-complete report (a recording cut short)."""
    with BagWriter(path) as bag:
        if scenario is not None:
            bag.keep_scenario(scenario)
        bag.add_topic("/uav/odom", "nav_msgs/msg/Odometry")
        bag.add_topic("/diagnostics", "diagnostic_msgs/msg/DiagnosticArray")
        for i in (1, 2):
            bag.add_topic(f"/usv_{i}/ground_truth/odom", "nav_msgs/msg/Odometry")
            bag.add_topic(f"/usv_{i}/pose", "geometry_msgs/msg/PoseStamped")
            bag.add_topic(f"/usv_{i}/lockstep/ack", "geometry_msgs/msg/TwistStamped")
            bag.add_topic(f"/usv_{i}/reference", "trajectory_msgs/msg/MultiDOFJointTrajectory")
            for key in CONTROLLER_STATE:
                bag.add_topic(controller_state_topic(i, key), "geometry_msgs/msg/Vector3Stamped")

        def step(k: int, stamp: int) -> None:
            lx, ly = d["leader"][k]
            bag.write("/uav/odom", _odom(stamp, "uav", lx, ly, UAV_Z_M, UAV_YAW), stamp, stamp)
            for i in range(2):
                name = f"/usv_{i + 1}"
                bag.write(name + "/ground_truth/odom", _odom(stamp, name, *d["usv"][k, i, :2], 0.0,
                                                             d["usv"][k, i, 2]), stamp, stamp)
                pose = None if np.isnan(d["est"][k, i, 0]) else d["est"][k, i]
                bag.write(name + "/pose", serialize_message(cv.pose_stamped(stamp, pose)), stamp, stamp)
                slot = d["leader"][k] + SLOTS[i]
                ref = cv.Reference(stamp, slot + 0.1, np.zeros(2), slot, np.array([0.8, 0.3]))
                bag.write(name + "/reference", serialize_message(cv.reference_msg(ref, name[1:])), stamp, stamp)
                if not np.isnan(d["v"][k, i]):
                    ack = TwistStamped()
                    ack.header.stamp = cv.to_stamp(stamp)
                    ack.twist.linear.x, ack.twist.angular.z = float(d["v"][k, i]), float(d["w"][k, i])
                    bag.write(name + "/lockstep/ack", serialize_message(ack), stamp, stamp)
                for key, rows in d["state"].items():
                    if not np.isnan(rows[k, i, 0]):
                        bag.write(controller_state_topic(i + 1, key),
                                  serialize_message(cv.vector_stamped(stamp, rows[k, i])), stamp, stamp)

        for k in range(K if cut is None else cut):
            step(k, k * DT_NS)
            if k == 12:
                step(k, k * DT_NS)  # a re-sent step repeats identical data
        if cut is not None:
            torn = cut * DT_NS
            bag.write("/uav/odom", _odom(torn, "uav", *d["leader"][cut], UAV_Z_M, UAV_YAW), torn, torn)
            bag.write("/usv_1/ground_truth/odom", _odom(torn, "usv_1", *d["usv"][cut, 0, :2], 0.0, 0.0), torn, torn)
            return
        final = (K - 1) * DT_NS
        status = DiagnosticStatus(name=RUN_COMPLETE,
                                  values=[KeyValue(key=key, value=val) for key, val in REPORT.items()])
        diag = DiagnosticArray(status=[status])
        diag.header.stamp = cv.to_stamp(final)
        bag.write("/diagnostics", serialize_message(diag), final, final)
        # Published after the end of the run: must not become a row.
        late = final + DT_NS
        bag.write("/uav/odom", _odom(late, "uav", 0.0, 0.0, UAV_Z_M, 0.0), late, late)
        for i in (1, 2):
            bag.write(f"/usv_{i}/ground_truth/odom", _odom(late, "x", 99.0, 99.0, 0.0, 0.0), late, late)


@pytest.fixture(scope="module")
def synthetic(tmp_path_factory: pytest.TempPathFactory) -> tuple[Path, dict[str, np.ndarray]]:
    d = _truth()
    path = tmp_path_factory.mktemp("synthetic") / "bag"
    _write_bag(path, d)
    return path, d


def _reference_record(d: dict[str, np.ndarray]) -> RunRecord:
    return RunRecord(t=d["t"], leader_xy=d["leader"], usv=d["usv"], est=d["est"], v=d["v"], w=d["w"])


def test_read_run_rebuilds_the_known_arrays(synthetic: tuple[Path, dict[str, np.ndarray]]) -> None:
    path, d = synthetic
    run = read_run(path)
    rec = run.record
    np.testing.assert_allclose(rec.t, d["t"], rtol=0, atol=1e-12)
    np.testing.assert_allclose(rec.leader_xy, d["leader"], rtol=0, atol=1e-12)
    np.testing.assert_allclose(rec.usv, d["usv"], rtol=0, atol=1e-12)
    np.testing.assert_allclose(rec.est, d["est"], rtol=0, atol=1e-12)  # NaN in the same places
    np.testing.assert_array_equal(rec.v, d["v"])
    np.testing.assert_array_equal(rec.w, d["w"])
    np.testing.assert_array_equal(run.slots, SLOTS)
    np.testing.assert_allclose(run.ref_slot_xy, d["leader"][:, None, :] + SLOTS, rtol=0, atol=1e-12)
    assert run.sim_report == REPORT and run.final_stamp_ns == (K - 1) * DT_NS
    assert run.controller_state.keys() == d["state"].keys()
    for key, rows in d["state"].items():
        np.testing.assert_allclose(run.controller_state[key], rows, rtol=0, atol=1e-12, err_msg=key)


def test_pixel_tracks_follow_the_nadir_pinhole(synthetic: tuple[Path, dict[str, np.ndarray]]) -> None:
    path, d = synthetic
    run = read_run(path)
    intr = CameraConfig().intrinsics  # the synthetic bag has no camera_info
    # Nadir camera rotated by the UAV yaw: x_c along (cos, sin), y_c along -(-sin, cos), depth = altitude.
    dx = d["usv"][:, :, 0] - d["leader"][:, None, 0]
    dy = d["usv"][:, :, 1] - d["leader"][:, None, 1]
    c, s = math.cos(UAV_YAW), math.sin(UAV_YAW)
    u = intr.fx * (c * dx + s * dy) / UAV_Z_M + intr.cx
    v = intr.fy * -(-s * dx + c * dy) / UAV_Z_M + intr.cy
    np.testing.assert_allclose(run.pixels_true, np.stack([u, v], axis=2), rtol=0, atol=1e-9)
    assert np.all(np.isnan(run.pixels_est[7, 1]))


def _assert_same(got: object, want: object, key: str) -> None:
    """Equal up to float rounding, recursing into lists and dicts; None only matches None."""
    if isinstance(want, dict):
        assert isinstance(got, dict) and got.keys() == want.keys(), key
        for k in want:
            _assert_same(got[k], want[k], f"{key}[{k}]")
    elif isinstance(want, list):
        assert isinstance(got, list) and len(got) == len(want), key
        for j, (g, w) in enumerate(zip(got, want)):
            _assert_same(g, w, f"{key}[{j}]")
    elif isinstance(want, float):
        np.testing.assert_allclose(got, want, rtol=1e-12, atol=1e-15, err_msg=key)
    else:
        assert got == want, key


def test_analyze_matches_summarize_and_writes_outputs(synthetic: tuple[Path, dict[str, np.ndarray]],
                                                      tmp_path: Path) -> None:
    path, d = synthetic
    metrics = analyze(path, tmp_path, band_m=0.01)
    expected = summarize(_reference_record(d), SLOTS, 0.01, V_LIMITS, W_LIMITS)
    for key, value in expected.items():
        _assert_same(metrics[key], value, key)
    assert metrics["missed_detections"] == 1 and metrics["steps"] == K
    assert metrics["saturation_fraction"] > 0.5  # all of USV 2's answers sit at the yaw-rate limit
    assert (metrics["stale_commands"], metrics["resent_steps"], metrics["pacing"]) == (2, 1, "lockstep")
    assert metrics["sim_time_s"] == pytest.approx((K - 1) * DT_NS * 1e-9, abs=1e-12)
    assert metrics["convergence_time_s"] is not None and metrics["max_abs_error_after_convergence_m"] is not None
    assert json.loads((tmp_path / "metrics.json").read_text()) == metrics
    for png in PLOTS.values():
        assert (tmp_path / png).read_bytes()[:8] == b"\x89PNG\r\n\x1a\n", png
        assert (tmp_path / png).stat().st_size > 1000, png
    report = (tmp_path / "report.md").read_text()
    assert all(f"]({png})" in report for png in PLOTS.values())
    assert "| convergence_time_s |" in report


def test_a_bag_cut_short_gives_the_metrics_of_the_steps_it_holds_whole(tmp_path: Path, capsys) -> None:
    d, cut = _truth(), K - 7
    _write_bag(tmp_path / "bag", d, cut=cut)
    metrics = analyze(tmp_path / "bag", tmp_path / "out", band_m=0.01)
    head = {key: rows[:cut] for key, rows in d.items() if key in ("t", "leader", "usv", "est", "v", "w")}
    expected = summarize(RunRecord(head["t"], head["leader"], head["usv"], head["est"], head["v"], head["w"]),
                         SLOTS, 0.01, V_LIMITS, W_LIMITS)
    for key, value in expected.items():
        _assert_same(metrics[key], value, key)
    assert metrics["steps"] == cut  # the torn step, one hull's ground truth short, is not one of them
    assert all(metrics[key] is None for key in ("stale_commands", "resent_steps", "sim_time_s", "pacing"))
    assert f"holds the run to t = {(cut - 1) * DT_NS * 1e-9:.2f} s only" in capsys.readouterr().err
    assert "a run the bag does not hold to its end" in (tmp_path / "out" / "report.md").read_text()


def test_main_writes_analysis_next_to_bag(synthetic: tuple[Path, dict[str, np.ndarray]], tmp_path: Path) -> None:
    path, _ = synthetic
    assert main([str(path), "--out", str(tmp_path / "out"), "--band", "0.02"]) == 0
    assert json.loads((tmp_path / "out" / "metrics.json").read_text())["band_m"] == 0.02
    assert main([str(tmp_path / "missing")]) == 1


def test_without_a_config_the_analysis_takes_the_scenario_the_bag_keeps(tmp_path: Path, capsys) -> None:
    harsh = Path(__file__).resolve().parents[2] / "config" / "harsh.yaml"
    _write_bag(tmp_path / "kept", _truth(), scenario=harsh)
    assert main([str(tmp_path / "kept"), "--out", str(tmp_path / "from_bag")]) == 0
    assert "the run's scenario, harsh.yaml, from the bag" in capsys.readouterr().out
    assert (tmp_path / "from_bag" / "harsh.yaml").read_bytes() == harsh.read_bytes()
    assert main([str(tmp_path / "kept"), "--out", str(tmp_path / "given"), "--config", str(harsh)]) == 0
    from_bag = json.loads((tmp_path / "from_bag" / "metrics.json").read_text())
    assert from_bag == json.loads((tmp_path / "given" / "metrics.json").read_text())
    assert from_bag["band_m"] == 0.1  # harsh's, not the paper's 0.005


def test_an_analysis_without_a_scenario_says_it_takes_the_papers(synthetic: tuple[Path, dict[str, np.ndarray]],
                                                                  tmp_path: Path, capsys) -> None:
    path, _ = synthetic
    assert main([str(path), "--out", str(tmp_path / "out")]) == 0
    assert "keeps no scenario and no --config was given: the paper's band (0.005 m)" in capsys.readouterr().err
    assert json.loads((tmp_path / "out" / "metrics.json").read_text())["band_m"] == 0.005


# --- the recorded paper run ------------------------------------------------------------------------------------


def test_step_tables_keep_complete_steps_and_fill_gaps_with_nan() -> None:
    from hawkeye_eval.evaluate import StepTables

    tables = StepTables(2)
    for stamp in (0, 10, 20, 30):
        tables.set_leader(stamp, (stamp, -stamp))
    for stamp in (0, 10, 30):  # step 20 has no ground truth; 30 comes after the final stamp
        for i in range(2):
            tables.set_usv(stamp, i, np.array([stamp, i, 0.0]))
    tables.set_estimate(10, 1, np.array([1.0, 2.0, 3.0]))
    tables.set_command(0, 0, 0.5, -0.25)
    tables.set_command(0, 0, 0.5, -0.25)  # a re-sent step overwrites its identical row
    steps = tables.steps(final_stamp=20)
    assert steps == [0, 10]
    rec = tables.record(steps)
    np.testing.assert_array_equal(rec.t, [0.0, 10e-9])
    np.testing.assert_array_equal(rec.leader_xy, [[0, 0], [10, -10]])
    assert np.isnan(rec.est[0]).all() and np.isnan(rec.est[1, 0]).all()
    np.testing.assert_array_equal(rec.est[1, 1], [1.0, 2.0, 3.0])
    np.testing.assert_array_equal(rec.v, [[0.5, np.nan], [np.nan, np.nan]])
    np.testing.assert_array_equal(rec.w, [[-0.25, np.nan], [np.nan, np.nan]])


def test_scenario_settings_are_the_runs_band_and_limits(tmp_path: Path) -> None:
    from hawkeye_eval.analyze import scenario_settings

    config = Path(__file__).resolve().parents[2] / "config"
    assert scenario_settings(config / "paper.yaml") == {"band_m": 0.005, "v_limits": (0.0, 1.5),
                                                        "w_limits": (-10.0, 10.0)}
    assert scenario_settings(config / "harsh.yaml") == {"band_m": 0.1, "v_limits": (-0.5, 1.5),
                                                        "w_limits": (-0.3, 0.3)}
    bad = tmp_path / "bad.yaml"
    bad.write_text("/**:\n  ros__parameters:\n    n_usv: 4\n    v_max_mps: -1.0\n")
    with pytest.raises(ValueError, match="v_max_mps"):
        scenario_settings(bad)
    bad.write_text("a: [1,\n")
    with pytest.raises(ValueError, match="bad.yaml"):
        scenario_settings(bad)
