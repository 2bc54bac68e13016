"""The graph split across hosts as the real system is split across computers, each host a Linux network namespace
of this machine, and the UAV-boat radio a lossy link between them (benchmarks/weak_link.py and its test).

Hosts: `uav` (camera, detector or ideal sensor, planner), `usv_<i>` (that boat's controller) and `world` (sim,
evaluator, recorder: the physics, including a boat's thrusters, and the record). Each has its loopback and one veth
`eth0`, bridged in a namespace of its own, so that nothing reaches this machine's own interfaces. Random loss
(iptables' statistic match; netem is not in every kernel) drops each packet between the UAV and a boat with
probability `loss`, where it arrives, in both directions; the world's links lose nothing. Discovery goes over the
bridge by multicast (ROS_AUTOMATIC_DISCOVERY_RANGE=SUBNET: the hosts have no other interface), with the
project's profile for ranges beyond the host (hawkeye_common.dds): Fast DDS takes shared memory between the
processes of one namespace and UDP between namespaces, as between computers. Needs root.
"""

from __future__ import annotations

import os
import re
import shutil
import subprocess
from dataclasses import dataclass, field

from hawkeye_common import topics
from hawkeye_common.dds import default_environment
from hawkeye_tools.scenario_nodes import NodeSpec

SUBNET = "10.213.0"  # /24 of the hosts' eth0 (inside the namespaces only)
UAV, WORLD = "uav", "world"
WORLD_NODES = ("sim", "evaluator", "recorder")


class HostsError(RuntimeError):
    """The hosts cannot be made here (not root, a command missing or failing); the message says which."""


def _run(*argv: str) -> str:
    try:
        done = subprocess.run(argv, check=True, capture_output=True, text=True)
    except FileNotFoundError:
        raise HostsError(f"{argv[0]} not found (Debian: apt-get install iproute2 iptables)") from None
    except subprocess.CalledProcessError as exc:
        raise HostsError(f"{' '.join(argv)} failed: {exc.stderr.strip()}") from None
    return done.stdout


def host_of(node: str) -> str:
    """The host that runs `node` ("planner", "usv_2/controller", "sim")."""
    if node in WORLD_NODES:
        return WORLD
    boat = node.partition("/")[0]
    return boat if boat.startswith("usv_") else UAV


def unavailable() -> str | None:
    """Why the hosts cannot be made on this machine, or None."""
    if os.geteuid() != 0:
        return "network namespaces need root"
    missing = [tool for tool in ("ip", "iptables") if shutil.which(tool) is None]
    return f"{' and '.join(missing)} not found (Debian: apt-get install iproute2 iptables)" if missing else None


@dataclass
class Hosts:
    """The UAV, `n_usv` boats and the world as network namespaces named `<prefix>-<host>`, the radio losing `loss`
    of its packets. Use as a context manager: the namespaces (and with them their links) go at its end."""

    n_usv: int
    loss: float
    prefix: str = field(default_factory=lambda: f"hawkeye{os.getpid()}")
    made: list[str] = field(default_factory=list)

    def __post_init__(self) -> None:
        if not 0.0 <= self.loss < 1.0:
            raise ValueError(f"loss must be in [0, 1), got {self.loss}")
        if not 1 <= self.n_usv <= 200:
            raise ValueError(f"n_usv must be in 1..200, got {self.n_usv}")

    @property
    def names(self) -> list[str]:
        return [UAV, WORLD, *(topics.usv_name(i) for i in range(1, self.n_usv + 1))]

    def netns(self, host: str) -> str:
        return f"{self.prefix}-{host}"

    def address(self, host: str) -> str:
        return f"{SUBNET}.{self.names.index(host) + 1}"

    def boats(self) -> list[str]:
        return self.names[2:]

    def __enter__(self) -> Hosts:
        try:
            self._make()
        except BaseException:
            self.remove()
            raise
        return self

    def __exit__(self, *_exc: object) -> None:
        self.remove()

    def _make(self) -> None:
        reason = unavailable()
        if reason:
            raise HostsError(reason)
        bridge = self.netns("bridge")
        self._add(bridge)
        _run("ip", "-n", bridge, "link", "add", "br0", "type", "bridge")
        _run("ip", "-n", bridge, "link", "set", "br0", "up")
        for k, host in enumerate(self.names):
            ns = self.netns(host)
            self._add(ns)
            port = f"port{k}"
            _run("ip", "link", "add", "eth0", "netns", ns, "type", "veth", "peer", "name", port, "netns", bridge)
            _run("ip", "-n", ns, "addr", "add", f"{self.address(host)}/24", "dev", "eth0")
            for dev in ("lo", "eth0"):
                _run("ip", "-n", ns, "link", "set", dev, "up")
            _run("ip", "-n", ns, "route", "add", "224.0.0.0/4", "dev", "eth0")  # discovery's multicast
            _run("ip", "-n", bridge, "link", "set", port, "master", "br0")
            _run("ip", "-n", bridge, "link", "set", port, "up")
        # Where a packet arrives: one rule that counts what comes from the far end, one that drops a share of it.
        for host, peers in ((UAV, self.boats()), *((boat, [UAV]) for boat in self.boats())):
            for peer in peers:
                rule = ["-A", "INPUT", "-s", self.address(peer)]
                self._iptables(host, *rule)
                if self.loss > 0.0:
                    self._iptables(host, *rule, "-m", "statistic", "--mode", "random", "--probability",
                                   f"{self.loss:.6f}", "-j", "DROP")

    def _add(self, ns: str) -> None:
        _run("ip", "netns", "add", ns)
        self.made.append(ns)

    def _iptables(self, host: str, *rule: str) -> str:
        return _run("ip", "netns", "exec", self.netns(host), "iptables", "-w", *rule)

    def remove(self) -> None:
        """Delete the namespaces this made (their veths go with them); quietly, as a clean-up."""
        for ns in reversed(self.made):
            subprocess.run(["ip", "netns", "delete", ns], capture_output=True)
        self.made.clear()

    def prefix_options(self, specs: list[NodeSpec]) -> list[str]:
        """bringup.py's --prefix options that start each of the graph's nodes on its host."""
        by_host: dict[str, list[str]] = {}
        for spec in specs:
            by_host.setdefault(host_of(spec.name), []).append(spec.name)
        return [f"--prefix={','.join(nodes)}=ip netns exec {self.netns(host)}" for host, nodes in by_host.items()]

    def radio_counts(self) -> dict[str, tuple[int, int]]:
        """Packets of the radio per direction ("uav->usv_1", "usv_1->uav", ...): (arrived at the host, dropped)."""
        counts = {}
        for host, peers in ((UAV, self.boats()), *((boat, [UAV]) for boat in self.boats())):
            listing = self._iptables(host, "-L", "INPUT", "-v", "-x", "-n")
            for peer in peers:
                rows = [line.split() for line in listing.splitlines()
                        if re.search(rf"\s{re.escape(self.address(peer))}\s", line)]
                arrived = int(rows[0][0]) if rows else 0
                dropped = sum(int(r[0]) for r in rows if "DROP" in r)
                counts[f"{peer}->{host}"] = (arrived, dropped)
        return counts


def environment(env: dict[str, str], domain_id: int) -> dict[str, str]:
    """`env` with what the hosts' participants need: discovery over their subnet (and so the project's network
    profile), the domain."""
    env = {key: value for key, value in env.items() if key != "FASTRTPS_DEFAULT_PROFILES_FILE"}
    return dict(default_environment({**env, "ROS_AUTOMATIC_DISCOVERY_RANGE": "SUBNET",
                                     "ROS_DOMAIN_ID": str(domain_id)}))
