"""Plant simulation node: steps the world (hawkeye_sim.world: the plant of hawkeye_sim.plant, the UAV of Eq. 9, or
with `uav.model: rigid_body` the quadrotor of Eq. 8, and the USVs of Eq. 6-7 or the Otter's dynamics, in the random
sea and current of `sea.*`, off in the paper scenario), publishes /clock, the UAV's odometry (with its true attitude
and angular velocity) and the USVs' ground truth (hawkeye_sim.world_messages), and applies /usv_<i>/cmd_vel.

The run's semantics are hawkeye_sim.run_core's: in `lockstep` step k+1 is taken once every controller has answered
step k (its ack on `usv_<i>/lockstep/ack` with the Twist of its cmd_vel) and the observer on `observer_topic` keeps
up; in `realtime` the steps follow the steady clock. This node gives the core its subscriptions, its steady clock
and its timers: the re-send check every lockstep_timeout_s / 4, the rejoin re-send every REJOIN_WAIT_S, and in real
time a tick in phase with the steps. Stepping starts once hawkeye_sim.start_barrier lets it: every node named in
`wait_for_nodes` has announced itself and matched, and the `recorder` records everything (or every one of
`recorder_topics`). docs/design.md has the protocol.
"""

from __future__ import annotations

import sys
import time
from typing import Any

from diagnostic_msgs.msg import DiagnosticStatus
from geometry_msgs.msg import Twist, TwistStamped
from rclpy.clock import Clock, ClockType
from std_msgs.msg import Header

from hawkeye_common import conversions as cv
from hawkeye_common import topics
from hawkeye_common.diagnostics import run_complete_report
from hawkeye_common.node_main import EXIT_OK, HawkeyeNode, run
from hawkeye_common.ros_params import NodeParams
from hawkeye_sim import world_messages
from hawkeye_sim.run_core import REJOIN_WAIT_S, RunCore
from hawkeye_sim.start_barrier import StartBarrier
from hawkeye_sim.world import Advance, World, configure

__all__ = ["SimNode", "configure", "main"]  # configure: the parameters it declares (hawkeye_tools.scenario_check)


class SimNode(HawkeyeNode):
    def __init__(self, **kwargs: Any) -> None:
        super().__init__("sim", **kwargs)
        self.cfg, self.plant = configure(NodeParams(self))
        self.world = World(self.cfg, self.plant)
        self.core = RunCore(self.world, self._publish_step, observer=bool(self.cfg.observer_topic),
                            trace=self.trace, on_advance=self._on_advance, on_finish=self._finish)
        n = self.plant.n_usv
        self._wall = Clock(clock_type=ClockType.STEADY_TIME)
        self._next_progress = self.cfg.progress_period_s
        self.pubs = [self.create_counted_publisher(p.msg_type, p.topic, p.qos) for p in world_messages.outputs(n)]
        for i in range(n):
            self.create_subscription(Twist, topics.cmd_vel(i + 1), lambda m, i=i: self._on_cmd(i, m),
                                     topics.STATE_QOS)
            self.create_subscription(TwistStamped, topics.ack(i + 1), lambda m, i=i: self._on_ack(i, m),
                                     topics.STATE_QOS)
        if self.cfg.observer_topic:
            self.create_subscription(Header, self.cfg.observer_topic, self._on_observer, topics.STATE_QOS)
        if self.cfg.pacing == "lockstep":
            self.create_timer(self.cfg.lockstep_timeout_s / 4, self._check_timeout, clock=self._wall)
            self.create_timer(REJOIN_WAIT_S, lambda: self.core.resend_for_rejoin(time.monotonic_ns()),
                              clock=self._wall)
        self.get_logger().info(
            f"{n} USVs, step {self.plant.cfg.step_s} s, duration {self.cfg.duration_s} s, pacing {self.cfg.pacing}, "
            f"UAV model {type(self.plant.uav).__name__}")
        self.barrier = StartBarrier(self, self.cfg.wait_for_nodes.split(","), self.cfg.recorder,
                                    self.cfg.recorder_topics)
        self.create_subscription(DiagnosticStatus, topics.NODE_READY, self._on_ready, topics.NODE_READY_QOS)
        self._start_timer = self.create_timer(0.02, self._start_when_ready, clock=self._wall)

    def _on_ready(self, msg: DiagnosticStatus) -> None:
        if not self.barrier.take(msg):
            self.log.warning(f"malformed announcement of {msg.name!r} dropped", throttle_duration_sec=5.0)
            return
        # A node of the run with a publisher matched on each of its subscriptions can take a step sent again now.
        matched = msg.name in self.barrier.wanted and all(
            n > 0 for n in self.barrier.announcements[msg.name].publishers_matched.values())
        if matched and self.core.rejoin(time.monotonic_ns()):
            self.get_logger().info(f"{msg.name} announced itself while step {self.plant.k} waits (restarted?): "
                                   f"re-sending the step every {REJOIN_WAIT_S:g} s until it is answered"
                                   + (" and observed" if self.cfg.observer_topic else ""))

    def _start_when_ready(self) -> None:
        pending = self.barrier.pending()
        if pending:
            self.log.info(f"waiting for {', '.join(pending[:4])}{' ...' if len(pending) > 4 else ''}",
                          throttle_duration_sec=2.0)
            return
        self._start_timer.cancel()
        self.stop_announcing()  # the barrier, the one reader of the announcements, has passed
        if self.cfg.pacing == "realtime":  # ticks in phase with the steps' wall times
            self.create_timer(self.plant.cfg.step_s, lambda: self.core.tick(time.monotonic_ns()), clock=self._wall)
        self.core.start(time.monotonic_ns())

    # --- inputs ------------------------------------------------------------------------------------------------
    def _on_cmd(self, i: int, msg: Twist) -> None:
        refused = self.core.command(i, *world_messages.command(msg), time.monotonic_ns())
        if refused is not None:
            self.refuse("/" + topics.cmd_vel(i + 1), refused, f"at step {self.plant.k}")

    def _on_ack(self, i: int, msg: TwistStamped) -> None:
        stamp, answer = world_messages.ack(msg)
        refused = self.core.ack(i, stamp, answer, time.monotonic_ns())
        if refused is not None:
            self.refuse("/" + topics.ack(i + 1), refused, f"stamped {stamp * 1e-9:.3f} s")

    def _on_observer(self, msg: Header) -> None:
        stamp = cv.to_ns(msg.stamp)
        refused = self.core.observed(stamp, time.monotonic_ns())
        if refused is not None:
            self.refuse(self.resolve_topic_name(self.cfg.observer_topic), refused, f"stamped {stamp * 1e-9:.3f} s")

    # --- what the core does ------------------------------------------------------------------------------------
    def _on_advance(self, advance: Advance) -> None:
        for i, stopped in advance.stops:
            self.get_logger().warning(
                f"usv_{i + 1}: no cmd_vel for {self.plant.cfg.command_timeout_s:g} s, its autopilot stops it"
                if stopped else f"usv_{i + 1}: cmd_vel again, its autopilot follows it")
        if advance.refused:
            self.log.warning(f"{advance.refused} non-finite cmd_vel ignored", throttle_duration_sec=1.0)

    def _publish_step(self) -> None:
        for pub, msg in zip(self.pubs, world_messages.observations(self.plant)):
            pub.publish(msg)
        self.trace.end(self.plant.t_ns)  # published
        t = self.plant.t_ns * 1e-9
        if t + 1e-9 >= self._next_progress:
            self._next_progress += self.cfg.progress_period_s
            self.get_logger().info(f"t = {t:6.2f} s of {self.cfg.duration_s:g} s, real-time factor "
                                   f"{t / max(self._wall_s(), 1e-9):.2f}, re-sent steps {self.core.resends}, "
                                   f"stale commands {self.core.stale}")

    def _check_timeout(self) -> None:
        waiting = self.core.check_timeout(time.monotonic_ns())
        if waiting is not None:
            missing = [f"usv_{i + 1}" for i in waiting.usvs] + ([self.cfg.observer_topic] if waiting.observer else [])
            self.log.warning(f"step {self.plant.k} (t = {self.plant.t_ns * 1e-9:.2f} s) unanswered by "
                             f"{missing}; re-sending", throttle_duration_sec=5.0)

    def _wall_s(self) -> float:
        """Wall time since the run started (s)."""
        return (time.monotonic_ns() - self.core.started_ns) * 1e-9

    def _finish(self) -> None:
        core, wall = self.core, self._wall_s()
        self.diagnostics_pub.publish(run_complete_report(self.plant.t_ns, core.run_values(wall)))
        self.get_logger().info(f"run complete: {self.plant.k} steps, {self.plant.t_ns * 1e-9:g} s simulated in "
                               f"{wall:.1f} s wall, stale commands {core.stale}, re-sent steps {core.resends}")
        self.finish(EXIT_OK)  # run() then waits until reliable readers have the last step


def main(argv: list[str] | None = None) -> int:
    return run(SimNode, "sim", argv)


if __name__ == "__main__":
    sys.exit(main())
