"""Plant simulation node: integrates the UAV (Eq. 9, or with `uav.model: rigid_body` the quadrotor of Eq. 8) and the
USVs (Eq. 6-7, drifted by the random sea and current of `sea.*`, off in the paper scenario), publishes /clock, the
UAV's odometry (with its true attitude and angular velocity) and the USVs' ground truth, and applies /usv_<i>/cmd_vel.

Pacing. `lockstep`: step k+1 is integrated only once every controller has answered step k (its ack on
`usv_<i>/lockstep/ack` carries the step's stamp and the same Twist as its cmd_vel); a step whose answers do not
arrive within `lockstep_timeout_s` of wall time is re-sent; with `observer_topic` set, an observer (the evaluator)
must also have taken in the step. `realtime`: steps follow the wall clock, and a USV whose answer to the previous
step has not arrived keeps its last command, which is counted as a stale command.

Start and end. Stepping starts once every node named in `wait_for_nodes` has announced itself on
`hawkeye/node_ready`, each of its subscriptions shows in the graph, the `recorder` subscribes to every topic those
nodes and the sim publish, and every publisher and subscription among them has matched every endpoint at the other
end of its topic (DDS drops a sample whose reader has not matched the writer yet, and repairs it only seconds
later): so no node and no bag misses the first step. The run ends after its last step is answered.
"""

from __future__ import annotations

import sys
import time
from dataclasses import dataclass

import numpy as np
from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus, KeyValue
from geometry_msgs.msg import Twist, TwistStamped
from nav_msgs.msg import Odometry
from rclpy.clock import Clock, ClockType
from rosgraph_msgs.msg import Clock as ClockMsg
from std_msgs.msg import Header

from hawkeye_common import conversions as cv
from hawkeye_common import topics
from hawkeye_common.config import param, require, require_positive
from hawkeye_common.node_main import (
    EXIT_OK,
    PUB,
    PUB_MATCHED,
    SUB,
    SUB_MATCHED,
    HawkeyeNode,
    fully_qualified_name,
    run,
)
from hawkeye_common.ros_params import declare_config
from hawkeye_common.flight_plan import FlightPlanConfig
from hawkeye_common.usv import UsvLimits, saturate
from hawkeye_sim.fossen import FossenUsvConfig, FossenUsvs
from hawkeye_sim.plant import make_uav
from hawkeye_sim.sea import RandomSea, SeaConfig
from hawkeye_sim.uav import UavConfig
from hawkeye_sim.usv import step_drifting_unicycle

PACINGS = ("lockstep", "realtime")
DYNAMICS = ("kinematic", "fossen")


@dataclass(frozen=True)
class SimConfig:
    step_s: float = param(0.05, "simulation (and camera, control) step", "s")
    duration_s: float = param(60.0, "simulated time after which the sim ends the run", "s")
    pacing: str = param("lockstep", "'lockstep' (deterministic, as fast as the graph can go) or 'realtime'")
    usv_dynamics: str = param("kinematic", "USV plant: 'kinematic' (the paper's unicycle, Eq. 6-7) or 'fossen' "
                              "(3-DOF Otter model with thrusters and autopilot, fossen.* parameters)")
    lockstep_timeout_s: float = param(2.0, "wall time after which an unanswered step is re-sent", "s")
    usv_initial_poses: tuple[float, ...] = param(
        [-20.0, -2.5, 0.0, -20.0, 7.5, 0.0, -20.0, -7.5, 0.0, -20.0, 2.5, 0.0],
        "initial [x, y, yaw] of USV 1..N, flattened", "m, m, rad")
    progress_period_s: float = param(5.0, "simulated time between progress log lines", "s")
    wait_for_nodes: str = param("", "comma-separated fully qualified names of nodes that must have announced "
                                "themselves on hawkeye/node_ready, with their subscriptions in the graph, before "
                                "the first step (empty = start at once), e.g. '/evaluator,/usv_1/controller'")
    recorder: str = param("", "fully qualified name of a recorder that must subscribe to every topic the "
                          "nodes of wait_for_nodes and the sim publish before the first step (empty = none)")
    observer_topic: str = param("", "std_msgs/Header topic of an observer that must have taken in each step before "
                                "the next one (lockstep only; empty = none), e.g. 'evaluator/step_done'")

    def __post_init__(self) -> None:
        require_positive(self, "step_s", "duration_s", "lockstep_timeout_s", "progress_period_s")
        require(self.pacing in PACINGS, "pacing", f"must be one of {PACINGS}, got {self.pacing!r}")
        require(self.usv_dynamics in DYNAMICS, "usv_dynamics",
                f"must be one of {DYNAMICS}, got {self.usv_dynamics!r}")
        require(len(self.usv_initial_poses) >= 3 and len(self.usv_initial_poses) % 3 == 0, "usv_initial_poses",
                f"needs 3 numbers [x, y, yaw] per USV, got {len(self.usv_initial_poses)}")
        require(all(np.isfinite(self.usv_initial_poses)), "usv_initial_poses", "must be finite")

    @property
    def n_usv(self) -> int:
        return len(self.usv_initial_poses) // 3

    @property
    def step_ns(self) -> int:
        return int(round(self.step_s * 1e9))


def _twist_tuple(t: Twist) -> tuple[float, ...]:
    return (t.linear.x, t.linear.y, t.linear.z, t.angular.x, t.angular.y, t.angular.z)


class SimNode(HawkeyeNode):
    def __init__(self, **kwargs) -> None:
        super().__init__("sim", **kwargs)
        self.cfg = declare_config(self, SimConfig)
        self.uav_cfg = declare_config(self, UavConfig, "uav.")
        self.limits = declare_config(self, UsvLimits)
        self.sea = RandomSea(declare_config(self, SeaConfig, "sea."))
        self.fossen = (FossenUsvs(declare_config(self, FossenUsvConfig, "fossen."), self.cfg.n_usv)
                       if self.cfg.usv_dynamics == "fossen" else None)
        n = self.cfg.n_usv
        self.uav = make_uav(self.uav_cfg, declare_config(self, FlightPlanConfig, "flight_plan."))
        self.usv = np.asarray(self.cfg.usv_initial_poses, float).reshape(n, 3)
        self.k = 0
        self.commands = np.zeros((n, 2))  # (v, w) applied over the current step
        self.drift = np.zeros((n, 2))  # sea and current velocity over the current step, m/s
        self._last_twist: list[tuple[float, ...] | None] = [None] * n
        self._ack: list[tuple[int, tuple[float, ...]] | None] = [None] * n
        self.stale_commands = 0
        self.resends = 0
        self.rejected_commands = 0
        self._wall = Clock(clock_type=ClockType.STEADY_TIME)
        self._t_start = time.monotonic()
        self._sent_at = 0.0
        self._next_progress = self.cfg.progress_period_s
        self._started = False
        self._done = False

        self.clock_pub = self.create_publisher(ClockMsg, topics.CLOCK, 10)
        self.odom_pub = self.create_publisher(Odometry, topics.UAV_ODOM, topics.STATE_QOS)
        self.gt_pubs = [self.create_publisher(Odometry, topics.ground_truth(i + 1), topics.STATE_QOS)
                        for i in range(n)]
        for i in range(n):
            self.create_subscription(Twist, topics.cmd_vel(i + 1), lambda m, i=i: self._on_cmd(i, m),
                                     topics.STATE_QOS)
            self.create_subscription(TwistStamped, topics.ack(i + 1), lambda m, i=i: self._on_ack(i, m),
                                     topics.STATE_QOS)
        self._observer_stamp: int | None = None
        if self.cfg.observer_topic:
            self.create_subscription(Header, self.cfg.observer_topic, self._on_observer, topics.STATE_QOS)
        if self.cfg.pacing == "lockstep":
            self.create_timer(self.cfg.lockstep_timeout_s / 4, self._check_timeout, clock=self._wall)
        else:
            self.create_timer(self.cfg.step_s, self._realtime_tick, clock=self._wall)
        self.get_logger().info(
            f"{n} USVs, step {self.cfg.step_s} s, duration {self.cfg.duration_s} s, pacing {self.cfg.pacing}, "
            f"UAV model {self.uav_cfg.model}")
        self._wanted = {"/" + name.strip().lstrip("/") for name in self.cfg.wait_for_nodes.split(",")
                        if name.strip()}
        # node -> ({published topic: subscriptions matched}, {subscribed topic: publishers matched})
        self._ready: dict[str, tuple[dict[str, int], dict[str, int]]] = {}
        self.create_subscription(DiagnosticStatus, topics.NODE_READY, self._on_ready, topics.NODE_READY_QOS)
        self._start_timer = self.create_timer(0.02, self._start_when_ready, clock=self._wall)

    def _on_ready(self, msg: DiagnosticStatus) -> None:
        values = {kv.key: kv.value for kv in msg.values}

        def matched(kind: str, count: str) -> dict[str, int]:
            return {k[len(kind):]: int(values.get(count + k[len(kind):], "0")) for k in values if k.startswith(kind)}

        try:
            self._ready[msg.name] = (matched(PUB, PUB_MATCHED), matched(SUB, SUB_MATCHED))
        except ValueError:
            self.get_logger().warn(f"malformed announcement of {msg.name!r} dropped", throttle_duration_sec=5.0)

    def _subscribers(self, topic: str) -> set[str]:
        return {fully_qualified_name(i.node_name, i.node_namespace)
                for i in self.get_subscriptions_info_by_topic(topic)}

    def _not_ready(self) -> list[str]:
        """What still holds back the first step, as readable items (empty when stepping may start)."""
        missing = sorted(self._wanted - self._ready.keys())
        if missing:
            return [f"announcement of {name}" for name in missing]
        pending = []
        for node in sorted(self._wanted):
            for topic, n in sorted(self._ready[node][1].items()):
                if node not in self._subscribers(topic):
                    pending.append(f"{node} on {topic}")
                elif n < self.count_publishers(topic):
                    pending.append(f"{node} to match {self.count_publishers(topic)} publishers on {topic}")
        pending += [f"{self.fully_qualified_name} to match {self.count_publishers(s.topic_name)} publishers on "
                    f"{s.topic_name}" for s in self.subscriptions
                    if s.get_publisher_count() < self.count_publishers(s.topic_name)]
        # Publishers and the subscriptions each has matched; the sim's own counts are live.
        own = [p for p in self.publishers if p.topic_name in self.published]
        matched = {self.fully_qualified_name: {p.topic_name: p.get_subscription_count() for p in own}}
        matched.update({node: self._ready[node][0] for node in self._wanted})
        recorder = "/" + self.cfg.recorder.lstrip("/") if self.cfg.recorder else None
        for topic in sorted(set().union(*matched.values())):
            subscribers = self._subscribers(topic)
            if recorder is not None and recorder not in subscribers:
                pending.append(f"{recorder} on {topic}")
            pending += [f"{node} to match {len(subscribers)} subscriptions on {topic}"
                        for node, counts in matched.items() if counts.get(topic, len(subscribers)) < len(subscribers)]
        return pending

    def _start_when_ready(self) -> None:
        pending = self._not_ready()
        if pending:
            self.get_logger().info(f"waiting for {', '.join(pending[:4])}{' ...' if len(pending) > 4 else ''}",
                                   throttle_duration_sec=2.0)
            return
        self._start_timer.cancel()
        self.stop_announcing()  # the barrier, the one reader of the announcements, has passed
        self._started = True
        self._t_start = time.monotonic()
        self._publish_step()

    @property
    def t_ns(self) -> int:
        return self.k * self.cfg.step_ns

    # --- inputs ------------------------------------------------------------------------------------------------
    def _on_cmd(self, i: int, msg: Twist) -> None:
        self._last_twist[i] = _twist_tuple(msg)
        self._maybe_advance()

    def _on_ack(self, i: int, msg: TwistStamped) -> None:
        self._ack[i] = (cv.to_ns(msg.header.stamp), _twist_tuple(msg.twist))
        self._maybe_advance()

    def _on_observer(self, msg: Header) -> None:
        self._observer_stamp = cv.to_ns(msg.stamp)
        self._maybe_advance()

    def _answered(self, i: int) -> bool:
        """USV i's controller answered the current step and its cmd_vel for that answer has arrived."""
        ack = self._ack[i]
        return ack is not None and ack[0] == self.t_ns and self._last_twist[i] == ack[1]

    # --- stepping ----------------------------------------------------------------------------------------------
    def _maybe_advance(self) -> None:
        if self.cfg.pacing != "lockstep" or not self._started or self._done:
            return
        observed = not self.cfg.observer_topic or self._observer_stamp == self.t_ns
        if observed and all(self._answered(i) for i in range(self.cfg.n_usv)):
            self._advance_or_finish()

    def _realtime_tick(self) -> None:
        """Advance to where the wall clock says the sim should be: a late tick catches up instead of letting the
        simulation fall behind real time."""
        if self._done or not self._started:
            return
        due = int((time.monotonic() - self._t_start) / self.cfg.step_s)
        while self.k < max(due, 1) and not self._done:
            for i in range(self.cfg.n_usv):
                if not self._answered(i):
                    self.stale_commands += 1
            self._advance_or_finish()

    def _advance_or_finish(self) -> None:
        """The last step ends the run once it has been answered, so every node has processed it."""
        if self.t_ns * 1e-9 + 1e-9 >= self.cfg.duration_s:
            self._finish()
        else:
            self._advance()

    def _advance(self) -> None:
        for i, tw in enumerate(self._last_twist):
            if tw is None:
                continue
            v, w = tw[0], tw[5]
            if not (np.isfinite(v) and np.isfinite(w)):
                self.rejected_commands += 1
                self.get_logger().warn(f"usv_{i + 1}: non-finite cmd_vel ignored", throttle_duration_sec=1.0)
                continue
            self.commands[i] = [v, w]
        v, w = saturate(self.commands[:, 0], self.commands[:, 1], self.limits)
        dt = self.cfg.step_s
        t = self.k * dt
        if self.fossen is None:
            self.drift = self.sea.velocity_disturbance(t + 0.5 * dt, self.usv[:, :2])
            self.usv = step_drifting_unicycle(self.usv, v, w, dt, self.drift)
        else:
            self.usv = self.fossen.step_in_sea(self.sea, t, self.usv, v, w, dt)
        self.uav.step(t, dt)
        self.k += 1
        self._publish_step()

    def _publish_step(self) -> None:
        t_ns = self.t_ns
        self.clock_pub.publish(ClockMsg(clock=cv.to_stamp(t_ns)))
        self.odom_pub.publish(cv.odometry(t_ns, "uav/base_link", self.uav.position, tuple(self.uav.attitude),
                                          self.uav.velocity, self.uav.angular_velocity))
        for i, pub in enumerate(self.gt_pubs):
            x, y, yaw = self.usv[i]
            velocity, w = self._true_velocity(i)
            pub.publish(cv.odometry(t_ns, f"{topics.usv_name(i + 1)}/base_link", np.array([x, y, 0.0]),
                                    (0.0, 0.0, float(yaw)), velocity, np.array([0.0, 0.0, w])))
        self._sent_at = time.monotonic()
        t = t_ns * 1e-9
        if t + 1e-9 >= self._next_progress:
            self._next_progress += self.cfg.progress_period_s
            wall = time.monotonic() - self._t_start
            self.get_logger().info(f"t = {t:6.2f} s of {self.cfg.duration_s:g} s, real-time factor "
                                   f"{t / max(wall, 1e-9):.2f}, re-sent steps {self.resends}, "
                                   f"stale commands {self.stale_commands}")

    def _true_velocity(self, i: int) -> tuple[np.ndarray, float]:
        """USV i's world velocity (3,) m/s and yaw rate rad/s over the step that ended in its present state."""
        yaw = self.usv[i, 2]
        c, s = np.cos(yaw), np.sin(yaw)
        if self.fossen is None:
            v, w = self.commands[i]
            return np.array([v * c + self.drift[i, 0], v * s + self.drift[i, 1], 0.0]), float(w)
        u, v, r = self.fossen.nu[i]
        return np.array([c * u - s * v, s * u + c * v, 0.0]), float(r)

    def _check_timeout(self) -> None:
        if self._started and not self._done and time.monotonic() - self._sent_at > self.cfg.lockstep_timeout_s:
            missing = [f"usv_{i + 1}" for i in range(self.cfg.n_usv) if not self._answered(i)]
            if self.cfg.observer_topic and self._observer_stamp != self.t_ns:
                missing.append(self.cfg.observer_topic)
            self.resends += 1
            self.get_logger().warn(f"step {self.k} (t = {self.t_ns * 1e-9:.2f} s) unanswered by {missing}; "
                                   "re-sending", throttle_duration_sec=5.0)
            self._publish_step()

    def _finish(self) -> None:
        self._done = True
        wall = time.monotonic() - self._t_start
        status = DiagnosticStatus(level=DiagnosticStatus.OK, name="sim: run complete", hardware_id="hawkeye_sim")
        status.message = "done"
        status.values = [KeyValue(key=k, value=str(v)) for k, v in (
            ("steps", self.k), ("sim_time_s", self.t_ns * 1e-9), ("stale_commands", self.stale_commands),
            ("resent_steps", self.resends), ("rejected_commands", self.rejected_commands),
            ("pacing", self.cfg.pacing), ("wall_time_s", round(wall, 3)))]
        diag = DiagnosticArray(status=[status])
        diag.header.stamp = cv.to_stamp(self.t_ns)
        self.diagnostics_pub.publish(diag)
        self.get_logger().info(f"run complete: {self.k} steps, {self.t_ns * 1e-9:g} s simulated in {wall:.1f} s "
                               f"wall, stale commands {self.stale_commands}, re-sent steps {self.resends}")
        self.finish(EXIT_OK)  # run() then waits until reliable readers have the last step


def main(argv: list[str] | None = None) -> int:
    return run(SimNode, "sim", argv)


if __name__ == "__main__":
    sys.exit(main())
