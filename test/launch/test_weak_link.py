"""The graph split across hosts (hawkeye_tools.hosts: network namespaces joined by a bridge, the UAV-boat radio
lossy) through the real launcher. Needs root and iptables, as CI has (.ci/run installs iptables)."""

from __future__ import annotations

import ast
import json
import os
import subprocess
import sys
from pathlib import Path

import pytest

from hawkeye_common.scenario import load_scenario
from hawkeye_eval.summary import metric_differences
from hawkeye_tools.hosts import Hosts, environment, unavailable
from hawkeye_tools.scenario_nodes import scenario_nodes

ROOT = Path(__file__).resolve().parents[2]
pytestmark = [pytest.mark.slow, pytest.mark.xdist_group("domains 153-154"),
              pytest.mark.skipif(unavailable() is not None, reason=f"hosts unavailable: {unavailable()}")]

RECEIVER = """
import socket, sys
sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
sock.setsockopt(socket.SOL_SOCKET, socket.SO_RCVBUF, 1 << 20)
sock.bind(("0.0.0.0", int(sys.argv[1])))
sock.settimeout(3.0)
print("ready", flush=True)
counts = {}
try:
    while True:
        _data, (source, _port) = sock.recvfrom(64)
        counts[source] = counts.get(source, 0) + 1
except socket.timeout:
    pass
print(counts, flush=True)
"""
SENDER = """
import socket, sys
sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
for k in range(int(sys.argv[3])):
    sock.sendto(b"x", (sys.argv[1], int(sys.argv[2])))
"""


def _in(hosts: Hosts, host: str, *argv: str, **kwargs) -> subprocess.Popen:
    return subprocess.Popen(["ip", "netns", "exec", hosts.netns(host), *argv], text=True, **kwargs)


def test_the_radio_loses_its_share_of_packets_and_the_world_link_none():
    sent = 400
    with Hosts(n_usv=1, loss=0.5) as hosts:
        made = list(hosts.made)
        receiver = _in(hosts, "usv_1", sys.executable, "-c", RECEIVER, "5999", stdout=subprocess.PIPE)
        assert receiver.stdout.readline().strip() == "ready"
        for host in ("uav", "world"):
            assert _in(hosts, host, sys.executable, "-c", SENDER, hosts.address("usv_1"), "5999", str(sent)).wait() == 0
        counts = ast.literal_eval(receiver.communicate(timeout=30)[0].strip())
        radio = hosts.radio_counts()
    assert counts[hosts.address("world")] == sent
    # Binomial(400, 0.5): 200 +/- 10; the bounds are 6 standard deviations out.
    assert 140 <= counts.get(hosts.address("uav"), 0) <= 260, counts
    arrived, dropped = radio["uav->usv_1"]
    assert arrived >= sent and arrived - dropped == counts[hosts.address("uav")]
    listed = subprocess.run(["ip", "netns", "list"], capture_output=True, text=True, check=True).stdout
    assert not any(ns in listed.split() for ns in made)  # gone with their links


def _bringup(config: Path, summary: Path, domain: int, env: dict[str, str], *extra: str) -> None:
    proc = subprocess.run([sys.executable, "-m", "hawkeye_tools.bringup", "--config", str(config), "--duration", "3",
                           "--domain-id", str(domain), "--summary", str(summary), "--bag", str(summary.with_suffix("")),
                           *extra], cwd=ROOT, env=env, capture_output=True, text=True, timeout=400)
    assert proc.returncode == 0, proc.stdout[-3000:] + proc.stderr[-3000:]


def test_lockstep_over_a_lossy_radio_gives_the_single_host_summary(tmp_path):
    config = ROOT / "config" / "paper_ideal.yaml"
    bringup, shared = load_scenario(config)
    specs = scenario_nodes(bringup.get("perception", "camera"), int(shared["n_usv"]), record=True)
    _bringup(config, tmp_path / "single.json", 153, dict(os.environ))
    with Hosts(int(shared["n_usv"]), loss=0.3) as hosts:
        _bringup(config, tmp_path / "split.json", 154, environment(dict(os.environ), 154),
                 *hosts.prefix_options(specs))
        radio = hosts.radio_counts()
    single, split = (json.loads((tmp_path / f"{name}.json").read_text()) for name in ("single", "split"))
    assert split["steps"] == 61 and split["recording"]["complete"]
    assert metric_differences(single, split, ignored={"resent_steps"}) == {}
    assert all(dropped > 0 for _arrived, dropped in radio.values()), radio  # the loss was there to be overcome
