"""Multi-process tests through the real launcher."""

from __future__ import annotations

import json
import os
import socket
import subprocess
import sys
import threading
import time
from pathlib import Path

import pytest
import yaml

# Multi-process runs; the module's tests share fixed DDS domains, so they run in one pytest-xdist worker.
pytestmark = [pytest.mark.slow, pytest.mark.xdist_group("domains 150-152")]

ROOT = Path(__file__).resolve().parents[2]
SUMMARY_KEYS = {
    "convergence_time_s", "convergence_times_s", "band_m", "physical_bound_s", "max_abs_error_after_convergence_m",
    "steady_state_max_error_m", "min_separation_m", "saturation_fraction", "perception_rms_error_m",
    "heading_rms_error_rad", "stale_commands", "sim_time_s", "wall_time_s", "real_time_factor", "bag",
}


def _bringup(*args: str, timeout: float = 240.0) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, "-m", "hawkeye_tools.bringup", *args], cwd=ROOT, capture_output=True,
                          text=True, timeout=timeout)


def test_short_ideal_run_records_and_summarises(tmp_path):
    summary_path, bag = tmp_path / "summary.json", tmp_path / "bag"
    proc = _bringup("--config", str(ROOT / "config" / "paper_ideal.yaml"), "--duration", "5", "--domain-id", "150",
                    "--summary", str(summary_path), "--bag", str(bag))
    assert proc.returncode == 0, proc.stdout[-3000:] + proc.stderr[-3000:]
    summary = json.loads(summary_path.read_text())
    assert SUMMARY_KEYS <= summary.keys()
    assert summary["sim_time_s"] == 5.0 and summary["stale_commands"] == 0
    assert set(summary["convergence_times_s"]) == {"0.005", "0.01", "0.02", "0.05"}
    assert summary["perception_rms_error_m"] == 0.0  # ideal sensing
    meta = yaml.safe_load((bag / "metadata.yaml").read_text())["rosbag2_bagfile_information"]
    counts = {t["topic_metadata"]["name"]: t["message_count"] for t in meta["topics_with_message_count"]}
    # Every message every node published is in the bag. The sim starts once the recorder subscribes to
    # every topic and all endpoints have matched, so no step is lost; re-sends of a step would add copies.
    assert counts["/usv_1/ground_truth/odom"] >= 101 and counts["/usv_1/cmd_vel"] >= 101
    recording = summary["recording"]
    assert recording["complete"], recording
    reported = {t: c for t, c in recording["topics"].items() if c["published"] is not None}
    assert {t: c["recorded"] for t, c in reported.items()} == {t: c["published"] for t, c in reported.items()}
    assert {t: counts.get(t, 0) for t in reported} == {t: c["published"] for t, c in reported.items()}
    assert set(recording["topics"]) - set(reported) <= {"/rosout", "/parameter_events"}
    assert "/usv_4/reference" in reported and "/evaluator/step_done" in reported and "/diagnostics" in reported
    assert "recorded = published on all" in proc.stdout
    assert "[sim]" in proc.stdout and "[bringup] summary" in proc.stdout
    # What the launcher gave the nodes is kept beside the summary, named in the output, and is all it gave them.
    params = tmp_path / "summary.params.yaml"
    assert summary["parameters"] == str(params) and f"[bringup] the launcher's parameters: {params}" in proc.stdout
    given = yaml.safe_load(params.read_text())
    assert given["/sim"]["ros__parameters"]["duration_s"] == 5.0
    assert {k: v["ros__parameters"] for k, v in given.items() if k.startswith("/usv_")} == {
        f"/usv_{i}/controller": {"pacing": "lockstep"} for i in range(1, 5)}
    # The bag keeps the scenario, and alone gives the same metrics as the live evaluator (`hawkeye analyze`).
    from hawkeye_bag.layout import bag_scenario
    from hawkeye_eval.analyze import analyze

    assert bag_scenario(bag) == ("paper_ideal.yaml", (ROOT / "config" / "paper_ideal.yaml").read_bytes())

    offline = analyze(bag, tmp_path / "analysis")
    for key in SUMMARY_KEYS - {"wall_time_s", "real_time_factor", "bag"}:
        assert offline[key] == summary[key], key
    assert (tmp_path / "analysis" / "report.md").exists()


def test_the_launchers_recorder_takes_no_exclusions(tmp_path):
    scenario = tmp_path / "excluding.yaml"
    scenario.write_text((ROOT / "config" / "paper_ideal.yaml").read_text()
                        + yaml.safe_dump({"/recorder": {"ros__parameters": {"exclude_topics": ["/clock"]}}}))
    proc = _bringup("--config", str(scenario), "--duration", "1", "--no-record", timeout=60)
    assert proc.returncode == 2, proc.stdout[-2000:] + proc.stderr[-2000:]
    assert "exclude_topics" in proc.stderr and "excluding.yaml" in proc.stderr


def test_a_recorder_limited_to_some_topics_records_those_and_the_run_starts(tmp_path):
    scenario = tmp_path / "limited.yaml"
    topics = ["/diagnostics", "usv_1/cmd_vel", "/clock"]
    scenario.write_text((ROOT / "config" / "paper_ideal.yaml").read_text()
                        + yaml.safe_dump({"/recorder": {"ros__parameters": {"topics": topics}}}))
    summary_path, bag = tmp_path / "summary.json", tmp_path / "bag"
    proc = _bringup("--config", str(scenario), "--duration", "1", "--domain-id", "150", "--summary",
                    str(summary_path), "--bag", str(bag), timeout=120)
    assert proc.returncode == 0, proc.stdout[-3000:] + proc.stderr[-3000:]
    recording = json.loads(summary_path.read_text())["recording"]
    recorded = {t for t, c in recording["topics"].items() if c["recorded"]}
    assert recorded == {"/diagnostics", "/usv_1/cmd_vel", "/clock"}
    assert recording["complete"] and recording["topics"]["/usv_1/cmd_vel"]["published"] >= 21
    bad = tmp_path / "bad.yaml"
    bad.write_text(scenario.read_text().replace("usv_1/cmd_vel", "usv 1/cmd_vel"))
    refused = _bringup("--config", str(bad), "--no-record", timeout=60)
    assert refused.returncode == 2 and "parameter 'topics': invalid topic name in the recorder" in refused.stderr


def test_a_misspelt_key_stops_the_launch_and_a_node_started_by_hand(tmp_path):
    """Before any node starts, the launcher names each misspelt key with its section and file; the sim started by
    hand on the file stops on the key of its own section."""
    misspelt = tmp_path / "misspelt.yaml"
    misspelt.write_text((ROOT / "config" / "paper.yaml").read_text().replace("    v_max_mps:", "    v_mx_mps:")
                        .replace("    duration_s:", "    duraton_s:"))
    proc = _bringup("--config", str(misspelt), "--no-record", timeout=60)
    assert proc.returncode == 2, proc.stdout[-2000:] + proc.stderr[-2000:]
    assert proc.stderr.splitlines() == [
        f"[bringup] {misspelt}: section '/**': unknown parameter 'v_mx_mps' (no node of the graph declares it; did "
        "you mean 'v_max_mps'?)",
        f"[bringup] {misspelt}: section '/sim': unknown parameter 'duraton_s' (/sim declares no such parameter; did "
        "you mean 'duration_s'?)"]
    assert "[bringup] scenario" not in proc.stdout  # no node started
    env = {**os.environ, "ROS_DOMAIN_ID": "152", "ROS_AUTOMATIC_DISCOVERY_RANGE": "LOCALHOST"}
    sim = subprocess.run([sys.executable, "-m", "hawkeye_sim.sim_node", "--ros-args", "--params-file", str(misspelt)],
                         cwd=ROOT, capture_output=True, text=True, timeout=60, env=env)
    assert sim.returncode == 2 and "Traceback" not in sim.stderr, sim.stderr
    assert f"parameter 'duraton_s': /sim declares no such parameter (section '/sim' of {misspelt})" in sim.stderr


def test_bad_scenario_is_refused_with_exit_2(tmp_path):
    bad = tmp_path / "bad.yaml"
    bad.write_text("/bringup:\n  ros__parameters:\n    perception: sonar\n/**:\n  ros__parameters:\n    n_usv: 4\n")
    proc = _bringup("--config", str(bad), "--no-record", timeout=60)
    assert proc.returncode == 2
    assert "perception" in proc.stderr


def test_a_value_a_node_refuses_stops_the_launch_before_any_node_starts(tmp_path):
    cfg = yaml.safe_load((ROOT / "config" / "paper_ideal.yaml").read_text())
    cfg["/**/controller"]["ros__parameters"]["delta"] = 0.5
    path = tmp_path / "bad_delta.yaml"
    path.write_text(yaml.safe_dump(cfg))
    proc = _bringup("--config", str(path), "--no-record", "--duration", "1", "--domain-id", "151",
                    "--summary", str(tmp_path / "s.json"), timeout=120)
    assert proc.returncode == 2 and "[bringup] scenario" not in proc.stdout
    assert f"[bringup] {path}: node /usv_1/controller: parameter 'delta'" in proc.stderr


def test_ctrl_c_stops_every_node(tmp_path):
    import signal

    proc = subprocess.Popen([sys.executable, "-m", "hawkeye_tools.bringup", "--config",
                             str(ROOT / "config" / "paper_ideal.yaml"), "--domain-id", "152", "--no-record",
                             "--summary", str(tmp_path / "s.json")], cwd=ROOT, stdout=subprocess.PIPE,
                            stderr=subprocess.STDOUT, text=True)
    try:
        for line in proc.stdout:  # wait until the run is going
            if "real-time factor" in line:
                break
        proc.send_signal(signal.SIGINT)
        out, _ = proc.communicate(timeout=60)
    finally:
        proc.kill()
    assert proc.returncode == 130, out[-2000:]
    assert "interrupted: all nodes stopped" in out
    # every node ended on SIGINT, none needed escalation (else `out` holds the stuck node's stacks)
    assert "still running" not in out, out[out.find("still running") - 200:]
    # Every node's command line names this run's overrides file, which lives in tmp_path.
    left = subprocess.run(["pgrep", "-f", str(tmp_path)], capture_output=True, text=True)
    assert left.stdout == "", f"nodes still running: {left.stdout}"


def test_a_node_stuck_after_sigint_has_its_stack_logged_then_is_terminated(capsys):
    from hawkeye_common.node_main import STACK_DUMP_SIGNAL
    from hawkeye_tools.bringup.supervisor import Child, Launcher

    # Stands in for a node stuck in its shutdown: it ignores SIGINT and dumps its stack on the launcher's signal.
    stuck = ("import faulthandler, signal, threading\n"
             "signal.signal(signal.SIGINT, signal.SIG_IGN)\n"
             f"faulthandler.register({int(STACK_DUMP_SIGNAL)})\n"
             "print('ready', flush=True)\n"
             "def wait_in_shutdown():\n"
             "    threading.Event().wait(60)\n"
             "wait_in_shutdown()\n")
    child = Child("stuck", [sys.executable, "-c", stuck])
    launcher = Launcher([child])
    launcher.start(dict(os.environ))
    try:
        deadline = time.monotonic() + 30.0
        while "ready" not in capsys.readouterr().out:
            assert child.proc.poll() is None, "the stand-in exited early"
            assert time.monotonic() < deadline, "the stand-in did not start"
        launcher.stop(grace_s=0.5)
    finally:
        child.proc.kill()
    out = capsys.readouterr().out
    assert child.proc.wait(timeout=5) == -15  # SIGTERM ended it
    assert "[bringup] stuck still running 0.5 s after SIGINT; where each is stuck:" in out
    assert "in wait_in_shutdown" in out and out.index("in wait_in_shutdown") < out.index("sending SIGTERM")


def test_the_detector_node_alone_refuses_inseparable_colours_at_start_up(tmp_path):
    """Started by hand on a params file whose usv_4 is nearly usv_1's red: exit 2 and one line naming the two
    hulls, the key and the file, no traceback (the check runs before the node waits for a frame)."""
    cfg = yaml.safe_load((ROOT / "config" / "paper.yaml").read_text())
    cfg["/**"]["ros__parameters"]["appearance.hull_rgb"] = [220, 40, 40, 40, 200, 60, 235, 205, 30, 225, 45, 40]
    path = tmp_path / "bad_colours.yaml"
    path.write_text(yaml.safe_dump(cfg))
    env = {**os.environ, "ROS_DOMAIN_ID": "152", "ROS_AUTOMATIC_DISCOVERY_RANGE": "LOCALHOST"}
    proc = subprocess.run([sys.executable, "-m", "hawkeye_perception.detector_node", "--ros-args", "--params-file",
                           str(path)], cwd=ROOT, capture_output=True, text=True, timeout=60, env=env)
    assert proc.returncode == 2
    lines = proc.stderr.strip().splitlines()
    assert len(lines) == 1 and "Traceback" not in proc.stderr, proc.stderr
    assert "appearance.hull_rgb" in lines[0] and str(path) in lines[0]
    assert "usv_1 (220, 40, 40) and usv_4 (225, 45, 40) cannot be told apart" in lines[0]


def test_a_command_delay_needs_the_in_process_mode_and_at_most_a_second(tmp_path):
    graph = _bringup("--command-delay", "0.01", "--no-record", timeout=60)
    assert graph.returncode == 2 and "--command-delay needs --in-process" in graph.stderr
    long = _bringup("--in-process", "--config", str(ROOT / "config" / "paper_ideal.yaml"), "--command-delay", "1.5",
                    "--summary", str(tmp_path / "s.json"), timeout=60)
    assert long.returncode == 2 and "must be in [0, 1] s" in long.stderr


def test_links_need_the_in_process_mode_and_a_spec_it_can_read(tmp_path):
    graph = _bringup("--delay", "/usv_*/pose=50", "--no-record", timeout=60)
    assert graph.returncode == 2 and "--delay and --loss need --in-process" in graph.stderr
    bad = _bringup("--in-process", "--loss", "/usv_*/pose=95", timeout=60)
    assert bad.returncode == 2 and "--loss '/usv_*/pose=95': PERCENT must be within 0 and 90" in bad.stderr


def test_an_in_process_run_over_late_lossy_links_says_how_its_frames_were_answered(tmp_path):
    summary_path = tmp_path / "s.json"
    radio = "/usv_*/controller"
    links = [option for topic in ("pose", "reference")
             for option in ("--delay", f"/usv_*/{topic}>{radio}=100~25", "--loss", f"/usv_*/{topic}>{radio}=50")]
    proc = _bringup("--in-process", "--config", str(ROOT / "config" / "paper_ideal.yaml"), "--duration", "10",
                    *links, "--link-seed", "2", "--summary", str(summary_path), timeout=120)
    assert proc.returncode == 0, proc.stdout[-3000:] + proc.stderr[-3000:]
    summary = json.loads(summary_path.read_text())
    assert summary["links"] == {
        "delays_ms": {f"/usv_*/{t}>{radio}": [100.0, 25.0] for t in ("pose", "reference")},
        "losses_percent": {f"/usv_*/{t}>{radio}": 50.0 for t in ("pose", "reference")}, "seed": 2}
    answers = summary["inputs"]["/usv_1/controller"]["answers"]
    assert answers["frames"] == 201 and answers["partial"] > 0 and answers["blind"] > 0
    assert summary["inputs"]["/planner"]["answers"]["whole"] == 201  # its own links lose nothing
    assert "[bringup] WARNING: the loop ran blind: /usv_1/controller answered" in proc.stdout
    assert summary["stale_commands"] == 4 * 201  # every answer comes after the next step


def test_each_process_takes_its_scheduling_policy(tmp_path):
    import argparse
    import functools

    from hawkeye_tools.bringup.plan import processes
    from hawkeye_tools.bringup.supervisor import _child_setup
    from hawkeye_tools.scenario_nodes import scenario_nodes

    specs = scenario_nodes("camera", 2, record=True)
    args = argparse.Namespace(container=["usv_*/controller"], config=ROOT / "config" / "paper.yaml", log_level=None)
    policies = {c.name: c.policy for c in processes(args, specs, tmp_path / "overrides.yaml")}
    assert policies == {"recorder": "idle", "evaluator": "idle", "sim": "other", "camera": "batch",
                        "detector": "batch", "planner": "batch", "container_1": "batch"}
    expected = {"other": os.sched_getscheduler(0), "batch": os.SCHED_BATCH, "idle": os.SCHED_IDLE}
    for policy, value in expected.items():
        out = subprocess.run([sys.executable, "-c", "import os; print(os.sched_getscheduler(0))"],
                             capture_output=True, text=True, preexec_fn=functools.partial(_child_setup, policy),
                             timeout=60)
        assert int(out.stdout) == value, policy


def test_containers_group_pipeline_stages_and_refuse_the_rest():
    from hawkeye_tools.bringup.plan import containers
    from hawkeye_tools.scenario_nodes import scenario_nodes

    specs = scenario_nodes("camera", 3, record=True)
    groups = containers(["planner,camera,detector", "usv_*/controller"], specs)
    assert [[s.name for s in g] for g in groups] == [
        ["camera", "detector", "planner"], ["usv_1/controller", "usv_2/controller", "usv_3/controller"]]
    for patterns, message in ((["sim"], "sim is not a pipeline stage"), (["evaluator,planner"], "evaluator is not"),
                              (["usv_9/*"], r"'usv_9/\*' matches none"), (["planner", "plan*"], "already in a")):
        with pytest.raises(ValueError, match=message):
            containers(patterns, specs)
    bad = _bringup("--container", "camera,sim", "--no-record", timeout=60)
    assert bad.returncode == 2 and "sim is not a pipeline stage" in bad.stderr


def test_a_child_that_dies_is_restarted_after_its_delay_and_one_that_keeps_dying_stops_the_run(tmp_path, capsys):
    from hawkeye_tools.bringup.supervisor import Child, Launcher, RespawnPolicy

    marker = tmp_path / "died_once"
    # Dies at its first start, then runs until stopped.
    flaky = Child("flaky", [sys.executable, "-c", f"import pathlib, sys, threading\np = pathlib.Path({str(marker)!r})\n"
                            "if not p.exists():\n    p.touch()\n    sys.exit(3)\nthreading.Event().wait(60)\n"],
                  respawn=True, stage=True)
    launcher = Launcher([flaky], RespawnPolicy(delay_s=0.3, max_restarts=1))
    launcher.start(dict(os.environ))
    try:
        flaky.proc.wait(timeout=30)  # its first life
        assert launcher.supervise(100.0) is None and flaky.respawn_at == pytest.approx(100.3)
        assert launcher.supervise(100.2) is None and flaky.restarts == 0  # within its delay
        assert launcher.supervise(100.3) is None and flaky.restarts == 1
        with pytest.raises(subprocess.TimeoutExpired):
            flaky.proc.wait(timeout=1.0)  # its second life goes on
        assert launcher.supervise(101.0) is None
    finally:
        launcher.stop(grace_s=1.0)
    out = capsys.readouterr().out
    assert "[bringup] flaky exited with code 3; restarting it in 0.3 s" in out
    assert f"[bringup] flaky restarted (pid {flaky.proc.pid}), restart 1" in out

    # Always dies: restarted max_restarts times, then the run stops, saying why.
    doomed = Child("doomed", [sys.executable, "-c", "import os, signal; os.kill(os.getpid(), signal.SIGKILL)"],
                   respawn=True, stage=True)
    launcher = Launcher([doomed], RespawnPolicy(delay_s=0.0, max_restarts=2))
    launcher.start(dict(os.environ))
    failed = None
    for k in range(3):
        doomed.proc.wait(timeout=30)
        failed = launcher.supervise(float(k))  # the death: a restart due at once, or the end
        if failed is None:
            assert launcher.supervise(float(k)) is None and doomed.restarts == k + 1
    assert failed == ("doomed killed by SIGKILL: 3 deaths within 60 s, more than --max-restarts 2: not restarting "
                      "it again") and doomed.restarts == 2
    plain = Child("plain", [sys.executable, "-c", "import sys; sys.exit(4)"])
    launcher = Launcher([plain])  # not marked: its first death stops the run
    launcher.start(dict(os.environ))
    plain.proc.wait(timeout=30)
    assert launcher.supervise(0.0) == "plain exited with code 4" and plain.restarts == 0


def test_only_pipeline_stages_respawn():
    import argparse

    from hawkeye_tools.bringup.plan import processes, with_respawn
    from hawkeye_tools.scenario_nodes import scenario_nodes

    specs = scenario_nodes("camera", 2, record=True)
    args = argparse.Namespace(container=["usv_*/controller"], config=ROOT / "config" / "paper.yaml", log_level=None)

    def marked(patterns):
        return [c.name for c in with_respawn(processes(args, specs, Path("overrides.yaml")), patterns) if c.respawn]

    assert marked("*") == ["camera", "detector", "planner", "container_1"]
    assert marked("planner,usv_2/controller") == ["planner", "container_1"]  # a container restarts as a whole
    assert marked(None) == marked("") == []
    for patterns, message in (("sim", "sim is not a pipeline stage"), ("recorder", "recorder is not"),
                              ("usv_9/*", r"'usv_9/\*' matches none")):
        with pytest.raises(ValueError, match=message):
            marked(patterns)
    for argv, message in ((["--respawn", "--no-respawn"], "exclude each other"),
                          (["--in-process", "--respawn"], "no processes to respawn"),
                          (["--respawn-delay", "-1"], "--respawn-delay must be >= 0"),
                          (["--max-restarts", "-1"], "--max-restarts must be >= 0")):
        bad = _bringup(*argv, "--no-record", timeout=60)
        assert bad.returncode == 2 and message in bad.stderr, argv
    bad = _bringup("--respawn", "evaluator", "--no-record", timeout=60)
    assert bad.returncode == 2 and "evaluator is not a pipeline stage" in bad.stderr


def test_prefixes_go_before_the_commands_of_the_nodes_they_name():
    import argparse

    from hawkeye_tools.bringup.plan import processes, with_prefixes
    from hawkeye_tools.scenario_nodes import scenario_nodes

    specs = scenario_nodes("ideal", 2, record=False)
    args = argparse.Namespace(container=["usv_*/controller"], config=ROOT / "config" / "paper_ideal.yaml",
                              log_level=None)

    def argv(options):
        return {c.name: c.argv for c in with_prefixes(processes(args, specs, Path("overrides.yaml")), options)}

    plain = argv([])
    prefixed = argv(["sim,evaluator=ip netns exec 'the world'", "usv_2/controller=nice -n 5"])
    assert prefixed["sim"] == ["ip", "netns", "exec", "the world", *plain["sim"]]
    assert prefixed["evaluator"][:4] == ["ip", "netns", "exec", "the world"]
    assert prefixed["container_1"] == ["nice", "-n", "5", *plain["container_1"]]  # the container holding usv_2's
    assert prefixed["planner"] == plain["planner"]
    for options, message in ((["planner"], "expected NODES=COMMAND"), (["planner="], "expected NODES=COMMAND"),
                             (["usv_9/*=nice"], r"'usv_9/\*' matches none"),
                             (["planner=nice", "plan*=nice"], "planner already has a prefix")):
        with pytest.raises(ValueError, match=message):
            argv(options)
    bad = _bringup("--in-process", "--prefix", "planner=nice", timeout=60)
    assert bad.returncode == 2 and "no node processes to prefix" in bad.stderr


def test_in_real_time_the_launcher_sets_the_pacing_and_the_controllers_take_its_defaults(tmp_path):
    """--realtime gives `pacing` to the sim and the controllers, and nothing else of theirs: in real time the
    controllers take the radio best effort and answer frames partly lost by their declared defaults, which `config
    show --pacing realtime` prints; what the scenario sets itself stays."""
    import argparse

    import rclpy

    from hawkeye_common.scenario import read_scenario
    from hawkeye_tools.bringup.plan import RunFiles, as_params_file, graph_parameters
    from hawkeye_tools.scenario_check import check_scenario

    path = tmp_path / "s.yaml"
    data = yaml.safe_load((ROOT / "config" / "paper_ideal.yaml").read_text())
    data["/**"]["ros__parameters"]["n_usv"] = 2
    data["/usv_2/controller"] = {"ros__parameters": {
        "partial_after_s": 0.05, "qos_overrides": {"/usv_2/pose": {"subscription": {"reliability": "reliable"}}}}}
    path.write_text(yaml.safe_dump(data))
    scenario = read_scenario(path)

    def launcher_sets(realtime: bool) -> dict:
        args = argparse.Namespace(realtime=realtime, duration=None, foxglove=None)
        pacing = "realtime" if realtime else "lockstep"
        return graph_parameters(args, scenario, check_scenario(scenario, pacing), RunFiles(tmp_path / "s.json"),
                                ["planner"], [])

    for realtime in (False, True):
        sets = launcher_sets(realtime)
        pacing = "realtime" if realtime else "lockstep"
        assert {k: v for k, v in sets.items() if k.startswith("/usv_")} == {
            f"/usv_{i}/controller": {"pacing": pacing} for i in (1, 2)}
        assert sets["/sim"]["pacing"] == pacing
    lockstep, realtime = check_scenario(scenario, "lockstep").nodes, check_scenario(scenario, "realtime").nodes

    def value(nodes: dict, node: str, name: str) -> object:
        return nodes[node][name].value

    for name, lockstep_value, realtime_value in (("partial_after_s", 0.0, 0.02), ("blind_after_s", 0.0, 0.06),
                                                 ("compensate_latency", False, True)):
        assert value(lockstep, "/usv_1/controller", name) == lockstep_value
        assert value(realtime, "/usv_1/controller", name) == realtime_value
    radio = "qos_overrides./usv_{i}/{topic}.subscription.reliability"
    assert value(lockstep, "/usv_1/controller", radio.format(i=1, topic="pose")) == "reliable"
    assert {value(realtime, "/usv_1/controller", radio.format(i=1, topic=t)) for t in ("pose", "reference")} == {
        "best_effort"}
    # What the scenario sets stays.
    assert value(realtime, "/usv_2/controller", "partial_after_s") == 0.05
    assert value(realtime, "/usv_2/controller", radio.format(i=2, topic="pose")) == "reliable"
    assert value(realtime, "/usv_2/controller", radio.format(i=2, topic="reference")) == "best_effort"
    # The file as the launcher writes it is one rcl parses (yaml.safe_dump would write anchors for shared objects).
    written = tmp_path / "launcher.yaml"
    written.write_text(yaml.safe_dump(as_params_file(launcher_sets(True))))
    context = rclpy.Context()
    context.init(["--ros-args", "--params-file", str(written)], domain_id=150)
    context.try_shutdown()


def test_a_killed_controller_is_restarted_and_rejoins_the_lockstep_at_the_step_it_left(tmp_path):
    """The sim's re-send timeout is out of reach: the restarted node's own announcement has the step re-sent."""
    import re
    import signal

    cfg = yaml.safe_load((ROOT / "config" / "paper_ideal.yaml").read_text())
    cfg["/sim"]["ros__parameters"]["lockstep_timeout_s"] = 600.0
    cfg["/sim"]["ros__parameters"]["progress_period_s"] = 2.0
    scenario = tmp_path / "scenario.yaml"
    scenario.write_text(yaml.safe_dump(cfg))
    summary_path = tmp_path / "summary.json"
    proc = subprocess.Popen([sys.executable, "-m", "hawkeye_tools.bringup", "--config", str(scenario), "--respawn",
                             "usv_*/controller", "--duration", "6", "--domain-id", "151", "--summary",
                             str(summary_path), "--bag", str(tmp_path / "bag")], cwd=ROOT, stdout=subprocess.PIPE,
                            stderr=subprocess.STDOUT, text=True)
    lines = []
    try:
        for line in proc.stdout:
            lines.append(line)
            if "[sim]" in line and re.search(r"t = +2\.00 s", line):
                # Every node's command line names this run's overrides file, which lives in tmp_path.
                pids = subprocess.run(["pgrep", "-f", f"{tmp_path}.*__node:=controller -r __ns:=/usv_2$"],
                                      capture_output=True, text=True).stdout.split()
                assert len(pids) == 1, pids
                os.kill(int(pids[0]), signal.SIGKILL)
                break
        try:
            out, _ = proc.communicate(timeout=180)
        except subprocess.TimeoutExpired as exc:  # its output comes as bytes, even in text mode
            rest = exc.output.decode(errors="replace") if isinstance(exc.output, bytes) else exc.output or ""
            pytest.fail("the run did not end: " + ("".join(lines) + rest)[-6000:])
    finally:
        proc.kill()
    out = "".join(lines) + out
    assert proc.returncode == 0, out[-3000:]
    assert "[bringup] usv_2/controller killed by SIGKILL; restarting it in 0.5 s" in out
    assert "/usv_2/controller announced itself while step" in out
    summary = json.loads(summary_path.read_text())
    assert summary["restarts"] == {f"usv_{i}/controller": int(i == 2) for i in range(1, 5)}
    assert summary["sim_time_s"] == 6.0 and summary["stale_commands"] == 0
    assert "restarts                                 usv_2/controller 1" in out
    # The killed process never reported what it published: its topics are not judged, the others are.
    recording = summary["recording"]
    assert recording["complete"], recording
    assert recording["topics"]["/usv_2/cmd_vel"]["published"] is None
    assert recording["topics"]["/usv_1/cmd_vel"]["published"] == recording["topics"]["/usv_1/cmd_vel"]["recorded"]


def test_a_foxglove_client_sees_the_camera_and_the_poses_of_a_real_time_run(tmp_path):
    """`--foxglove`: a WebSocket client (the tests' own, foxglove.sdk.v1) connected during a real-time run is
    advertised the camera's image and USV 1's pose as CDR with ros2msg schemas, and receives both, as rclpy reads
    them; the run itself ends as it would without it."""
    from rclpy.serialization import deserialize_message
    from geometry_msgs.msg import PoseStamped
    from sensor_msgs.msg import Image

    from foxglove_client import FoxgloveClient

    with socket.socket() as probe:  # a free port
        probe.bind(("127.0.0.1", 0))
        port = probe.getsockname()[1]
    summary = tmp_path / "summary.json"
    run = subprocess.Popen([sys.executable, "-m", "hawkeye_tools.bringup", "--config",
                            str(ROOT / "config" / "paper.yaml"), "--realtime", "--duration", "8", "--no-record",
                            "--domain-id", "151", "--summary", str(summary), "--foxglove", f"127.0.0.1:{port}"],
                           cwd=ROOT, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)
    lines: list[str] = []
    listening = threading.Event()

    def drain() -> None:  # the launcher's output, read to the end so that it never blocks on a full pipe
        for line in run.stdout:
            lines.append(line)
            if f"Foxglove WebSocket server on ws://127.0.0.1:{port}" in line:
                listening.set()

    reader = threading.Thread(target=drain, daemon=True)
    reader.start()
    try:
        assert listening.wait(timeout=90), "".join(lines)[-3000:]
        with FoxgloveClient.connect(f"ws://127.0.0.1:{port}") as client:
            image, pose = "/uav/camera/image_raw", "/usv_1/pose"
            client.until(lambda: {image, pose} <= client.channels.keys(), timeout_s=60)
            for topic, type_name in ((image, "sensor_msgs/msg/Image"), (pose, "geometry_msgs/msg/PoseStamped")):
                channel = client.channels[topic]
                assert (channel["encoding"], channel["schemaEncoding"], channel["schemaName"]) == \
                    ("cdr", "ros2msg", type_name)
                client.subscribe(topic)
            client.until(lambda: client.received(image) and client.received(pose), timeout_s=60)
            assert "time" in client.server_info["capabilities"]  # on sim time
            client.until(lambda: client.times, timeout_s=30)  # the bridge runs on what the loop leaves it
        frame = deserialize_message(client.received(image)[0][1], Image)
        assert (frame.width, frame.height, frame.encoding) == (512, 512, "rgb8")
        assert deserialize_message(client.received(pose)[-1][1], PoseStamped).header.frame_id == "map"
        run.wait(timeout=120)
    finally:
        run.kill()
        reader.join(timeout=10)
    assert run.returncode == 0, "".join(lines)[-3000:]
    assert json.loads(summary.read_text())["steps"] == round(8 / 0.05) + 1  # step 0 to step 160
