"""Plant simulation node: steps the world (hawkeye_sim.plant: the UAV of Eq. 9, or with `uav.model: rigid_body` the
quadrotor of Eq. 8, and the USVs of Eq. 6-7 or the Otter's dynamics, in the random sea and current of `sea.*`, off in
the paper scenario), publishes /clock, the UAV's odometry (with its true attitude and angular velocity) and the USVs'
ground truth, and applies /usv_<i>/cmd_vel.

Pacing. `lockstep`: step k+1 is integrated only once every controller has answered step k (its ack on
`usv_<i>/lockstep/ack` carries the step's stamp and the same Twist as its cmd_vel); a step whose answers do not
arrive within `lockstep_timeout_s` of wall time is re-sent; with `observer_topic` set, an observer (the evaluator)
must also have taken in step k-1 (so that it works beside step k rather than on the loop's path), and the last
step before the run ends. A node of `wait_for_nodes` that announces itself while a step waits (it was restarted)
gets the step re-sent at once, once it has matched its publishers, and again every REJOIN_WAIT_S until it is
answered and the observer has taken that step itself (not only the one before: the observer may match the new
node's publishers after the sim has, and would then miss its answer and hold back the next step for good).
An ack or an observer's report stamped ahead of the step in hand is refused and counted: it can only be a stranger's.
`realtime`: steps follow the wall clock; each cmd_vel is applied from the moment it arrives, within the step, as a
boat's autopilot would; a USV whose answer to the previous step has not arrived at the next step's time counts a
stale command.

Start and end. Stepping starts once hawkeye_sim.start_barrier lets it: every node named in `wait_for_nodes` has
announced itself and matched, and the `recorder` records everything (or every one of `recorder_topics`). The run ends
after its last step is answered.
"""

from __future__ import annotations

import sys
import time
from dataclasses import dataclass
from typing import Any

import numpy as np
from diagnostic_msgs.msg import DiagnosticStatus
from geometry_msgs.msg import Twist, TwistStamped
from nav_msgs.msg import Odometry
from rclpy.clock import Clock, ClockType
from rclpy.qos import QoSProfile
from rosgraph_msgs.msg import Clock as ClockMsg
from std_msgs.msg import Header

from hawkeye_common import conversions as cv
from hawkeye_common import topics
from hawkeye_common.config import Params, param, require, require_positive
from hawkeye_common.diagnostics import run_complete_report
from hawkeye_common.node_main import EXIT_OK, HawkeyeNode, run
from hawkeye_common.ros_params import NodeParams
from hawkeye_common.stage import Port
from hawkeye_sim.plant import Plant
from hawkeye_sim.start_barrier import StartBarrier

PACINGS = ("lockstep", "realtime")
TOO_MANY_COMMANDS = "more than max_commands_per_step"  # why the sim refused a cmd_vel
# Why it refused an ack or the observer's report: no node answers, or has taken, a step the sim has not published.
AHEAD_OF_STEP = "stamp ahead of the step in hand"
REJOIN_WAIT_S = 0.25  # wall time a lockstep step must have waited before a node's announcement re-sends it


@dataclass(frozen=True)
class SimConfig:
    """The run's length and pacing, and what the first step waits for (the plant's parameters:
    hawkeye_sim.plant)."""

    duration_s: float = param(60.0, "simulated time after which the sim ends the run", "s")
    pacing: str = param("lockstep", "'lockstep' (deterministic, as fast as the graph can go) or 'realtime'")
    lockstep_timeout_s: float = param(2.0, "wall time after which an unanswered step is re-sent", "s")
    max_commands_per_step: int = param(4, "cmd_vel messages a USV's autopilot takes per published step (a re-sent "
                                       "step counts afresh); more are refused, so that a flood of them cannot "
                                       "slow the world's steps")
    progress_period_s: float = param(5.0, "simulated time between progress log lines", "s")
    wait_for_nodes: str = param("", "comma-separated fully qualified names of nodes that must have announced "
                                "themselves on hawkeye/node_ready, with their subscriptions in the graph, before "
                                "the first step (empty = start at once), e.g. '/evaluator,/usv_1/controller'")
    recorder: str = param("", "fully qualified name of a recorder that must subscribe to every topic the "
                          "nodes of wait_for_nodes and the sim publish before the first step (empty = none)")
    recorder_topics: tuple[str, ...] = param([], "the only topics, fully qualified, that recorder records and so "
                                             "must subscribe to (empty = every topic)")
    observer_topic: str = param("", "std_msgs/Header topic of an observer that must have taken in each step before "
                                "the one after the next (it runs one step behind, beside the loop) and the last "
                                "step before the run ends (lockstep only; empty = none), e.g. "
                                "'evaluator/step_done'")

    def __post_init__(self) -> None:
        require_positive(self, "duration_s", "lockstep_timeout_s", "progress_period_s", "max_commands_per_step")
        require(self.pacing in PACINGS, "pacing", f"must be one of {PACINGS}, got {self.pacing!r}")

    def is_last(self, t_ns: int) -> bool:
        """Whether the step at t_ns (ns) is the run's last."""
        return t_ns * 1e-9 + 1e-9 >= self.duration_s


def configure(params: Params) -> tuple[SimConfig, Plant]:
    """The run's settings and the plant, from the sim node's parameters (all it declares)."""
    return params.config(SimConfig), Plant.from_params(params)


def outputs(n_usv: int) -> list[Port]:
    """The sim's publications, in the order `observations` gives their messages."""
    return [Port(topics.CLOCK, ClockMsg, QoSProfile(depth=10)), Port(topics.UAV_ODOM, Odometry),
            *[Port(topics.ground_truth(i + 1), Odometry) for i in range(n_usv)]]


def observations(plant: Plant) -> list[Any]:
    """The messages of the plant's present step, one per `outputs` port: /clock, the UAV's odometry, the USVs'
    ground truth (the odometries serialized: hawkeye_common.cdr)."""
    t_ns, uav = plant.t_ns, plant.uav
    msgs: list[Any] = [ClockMsg(clock=cv.to_stamp(t_ns)),
                       cv.odometry_cdr(t_ns, "uav/base_link", uav.position, tuple(uav.attitude), uav.velocity,
                                       uav.angular_velocity)]
    for i in range(plant.n_usv):
        x, y, yaw = plant.usv[i]
        velocity, w = plant.usv_velocity(i)
        msgs.append(cv.odometry_cdr(t_ns, f"{topics.usv_name(i + 1)}/base_link", np.array([x, y, 0.0]),
                                    (0.0, 0.0, float(yaw)), velocity, np.array([0.0, 0.0, w])))
    return msgs


def twist_command(msg: Twist) -> tuple[float, float]:
    """(v m/s, w rad/s) of a USV's cmd_vel: the unicycle's forward speed and turn rate."""
    return msg.linear.x, msg.angular.z


def run_values(plant: Plant, pacing: str, wall_s: float, stale: int = 0, resent: int = 0,
               rejected: int = 0) -> dict[str, object]:
    """The values of the sim's end-of-run report (hawkeye_common.diagnostics.RUN_COMPLETE)."""
    return {"steps": plant.k, "sim_time_s": plant.t_ns * 1e-9, "stale_commands": stale, "resent_steps": resent,
            "rejected_commands": rejected, "pacing": pacing, "wall_time_s": round(wall_s, 3)}


def _twist_tuple(t: Twist) -> tuple[float, ...]:
    return (t.linear.x, t.linear.y, t.linear.z, t.angular.x, t.angular.y, t.angular.z)


class SimNode(HawkeyeNode):
    def __init__(self, **kwargs: Any) -> None:
        super().__init__("sim", **kwargs)
        self.cfg, self.plant = configure(NodeParams(self))
        n = self.plant.n_usv
        self._last_twist: list[Twist | None] = [None] * n
        self._arrived: list[tuple[float, int, Twist]] = []  # real time: (monotonic s, USV, cmd_vel) not yet applied
        self._ack: list[tuple[int, tuple[float, ...]] | None] = [None] * n
        self._commands_taken = [0] * n  # cmd_vel messages taken since the step was published
        self.stale_commands = 0
        self.resends = 0
        self.rejected_commands = 0
        self._wall = Clock(clock_type=ClockType.STEADY_TIME)
        self._t_start = time.monotonic()
        self._sent_at = 0.0
        self._next_progress = self.cfg.progress_period_s
        self._started = False
        self._done = False

        self.pubs = [self.create_counted_publisher(p.msg_type, p.topic, p.qos) for p in outputs(n)]
        for i in range(n):
            self.create_subscription(Twist, topics.cmd_vel(i + 1), lambda m, i=i: self._on_cmd(i, m),
                                     topics.STATE_QOS)
            self.create_subscription(TwistStamped, topics.ack(i + 1), lambda m, i=i: self._on_ack(i, m),
                                     topics.STATE_QOS)
        self._observer_stamp: int | None = None
        if self.cfg.observer_topic:
            self.create_subscription(Header, self.cfg.observer_topic, self._on_observer, topics.STATE_QOS)
        self._rejoining = False  # a node announced itself while the step in hand waited (lockstep)
        if self.cfg.pacing == "lockstep":
            self.create_timer(self.cfg.lockstep_timeout_s / 4, self._check_timeout, clock=self._wall)
            self.create_timer(REJOIN_WAIT_S, self._resend_for_rejoin, clock=self._wall)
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
        if self._rejoins(msg.name):
            self._rejoining = True
            self.get_logger().info(f"{msg.name} announced itself while step {self.plant.k} waits (restarted?): "
                                   f"re-sending the step every {REJOIN_WAIT_S:g} s until it is answered"
                                   + (" and observed" if self.cfg.observer_topic else ""))
            self._resend_for_rejoin()

    def _resend_for_rejoin(self) -> None:
        """Re-send the waiting step for a node that rejoined, until it is answered (and observed): the node's
        subscriptions have matched, but the writers at their other ends, and the readers of its answers, may
        match a little later."""
        if self._rejoining and not self._done and time.monotonic() - self._sent_at >= REJOIN_WAIT_S:
            self.resends += 1
            self._publish_step()

    def _rejoins(self, name: str) -> bool:
        """In lockstep, a node of the run (re)started while a step has waited for answers for REJOIN_WAIT_S, and
        matched a publisher on each of its subscriptions: it can take the step if it is sent again now."""
        if (self.cfg.pacing != "lockstep" or not self._started or self._done or name not in self.barrier.wanted
                or time.monotonic() - self._sent_at < REJOIN_WAIT_S):
            return False
        return all(n > 0 for n in self.barrier.announcements[name].publishers_matched.values())

    def _start_when_ready(self) -> None:
        pending = self.barrier.pending()
        if pending:
            self.log.info(f"waiting for {', '.join(pending[:4])}{' ...' if len(pending) > 4 else ''}",
                          throttle_duration_sec=2.0)
            return
        self._start_timer.cancel()
        self.stop_announcing()  # the barrier, the one reader of the announcements, has passed
        self._started = True
        self._t_start = time.monotonic()
        if self.cfg.pacing == "realtime":  # ticks in phase with the steps' wall times
            self.create_timer(self.plant.cfg.step_s, self._realtime_tick, clock=self._wall)
        self._publish_step()

    # --- inputs ------------------------------------------------------------------------------------------------
    def _on_cmd(self, i: int, msg: Twist) -> None:
        self._commands_taken[i] += 1
        if self._commands_taken[i] > self.cfg.max_commands_per_step:
            self.refuse("/" + topics.cmd_vel(i + 1), TOO_MANY_COMMANDS, f"at step {self.plant.k}")
            return
        self._last_twist[i] = msg
        if self.cfg.pacing == "realtime":
            self._arrived.append((time.monotonic(), i, msg))
        self._maybe_advance()

    def _on_ack(self, i: int, msg: TwistStamped) -> None:
        stamp = cv.to_ns(msg.header.stamp)
        if stamp > self.plant.t_ns:  # it would stand in for the real answer until that came again
            self.refuse("/" + topics.ack(i + 1), AHEAD_OF_STEP, f"stamped {stamp * 1e-9:.3f} s")
            return
        self._ack[i] = (stamp, _twist_tuple(msg.twist))
        self.trace.mark(stamp, f"ack_{i + 1}")
        self._maybe_advance()

    def _on_observer(self, msg: Header) -> None:
        stamp = cv.to_ns(msg.stamp)
        if stamp > self.plant.t_ns:  # it would let every later step go on without the observer
            self.refuse(self.resolve_topic_name(self.cfg.observer_topic), AHEAD_OF_STEP,
                        f"stamped {stamp * 1e-9:.3f} s")
            return
        self._observer_stamp = stamp if self._observer_stamp is None else max(self._observer_stamp, stamp)
        self._maybe_advance()

    def _observed(self) -> bool:
        """The observer keeps up: it has the step before this one (this one, at the last step or a node's
        rejoin)."""
        if not self.cfg.observer_topic:
            return True
        whole = self.cfg.is_last(self.plant.t_ns) or self._rejoining
        needed = self.plant.t_ns if whole else self.plant.t_ns - self.plant.cfg.step_ns
        return needed < 0 or (self._observer_stamp is not None and self._observer_stamp >= needed)

    def _answered(self, i: int) -> bool:
        """USV i's controller answered the current step and its cmd_vel for that answer has arrived."""
        ack, twist = self._ack[i], self._last_twist[i]
        return ack is not None and twist is not None and ack[0] == self.plant.t_ns and _twist_tuple(twist) == ack[1]

    # --- stepping ----------------------------------------------------------------------------------------------
    def _maybe_advance(self) -> None:
        if self.cfg.pacing != "lockstep" or not self._started or self._done:
            return
        if self._observed() and all(self._answered(i) for i in range(self.plant.n_usv)):
            self._advance_or_finish()

    def _realtime_tick(self) -> None:
        """Advance to where the wall clock says the sim should be: a late tick catches up instead of letting the
        simulation fall behind real time."""
        if self._done or not self._started:
            return
        due = int((time.monotonic() - self._t_start) / self.plant.cfg.step_s)
        while self.plant.k < max(due, 1) and not self._done:
            for i in range(self.plant.n_usv):
                if not self._answered(i):
                    self.stale_commands += 1
            self._advance_or_finish()

    def _advance_or_finish(self) -> None:
        """The last step ends the run once it has been answered, so every node has processed it."""
        if self.cfg.is_last(self.plant.t_ns):
            self._finish()
        else:
            self._advance()

    def _advance(self) -> None:
        started = time.monotonic_ns()
        self._rejoining = False
        if self.cfg.pacing == "realtime":
            switches = self._switches()
        else:  # the answers to the step, from its start
            switches = [(0.0, i, *twist_command(t)) for i, t in enumerate(self._last_twist) if t is not None]
        stopped = self.plant.stopped.copy()
        refused = self.plant.advance(switches)
        for i in range(self.plant.n_usv):
            if self.plant.stopped[i] != stopped[i]:
                self.get_logger().warning(
                    f"usv_{i + 1}: no cmd_vel for {self.plant.cfg.command_timeout_s:g} s, its autopilot stops it"
                    if self.plant.stopped[i] else f"usv_{i + 1}: cmd_vel again, its autopilot follows it")
        if refused:
            self.rejected_commands += refused
            self.log.warning(f"{refused} non-finite cmd_vel ignored", throttle_duration_sec=1.0)
        self.trace.mark(self.plant.t_ns, "start", started)
        self._publish_step()

    def _switches(self) -> list[tuple[float, int, float, float]]:
        """The commands that arrived while the present step ran in wall time, each applied from its arrival on, as
        a boat's autopilot would (hawkeye_sim.plant.Plant.advance); later ones wait for the next step."""
        dt = self.plant.cfg.step_s
        begins = self._sent_at  # when the present step was published: its start in wall time
        now = [a for a in self._arrived if a[0] < begins + dt]
        self._arrived = [a for a in self._arrived if a[0] >= begins + dt]
        return [((at - begins) / dt, i, *twist_command(msg)) for at, i, msg in now]

    def _publish_step(self) -> None:
        self._commands_taken = [0] * self.plant.n_usv
        for pub, msg in zip(self.pubs, observations(self.plant)):
            pub.publish(msg)
        self.trace.end(self.plant.t_ns)  # published
        self._sent_at = time.monotonic()
        self.plant.prepare()  # the UAV's next step, beside the camera's frame rather than after the commands
        t = self.plant.t_ns * 1e-9
        if t + 1e-9 >= self._next_progress:
            self._next_progress += self.cfg.progress_period_s
            wall = time.monotonic() - self._t_start
            self.get_logger().info(f"t = {t:6.2f} s of {self.cfg.duration_s:g} s, real-time factor "
                                   f"{t / max(wall, 1e-9):.2f}, re-sent steps {self.resends}, "
                                   f"stale commands {self.stale_commands}")

    def _check_timeout(self) -> None:
        if self._started and not self._done and time.monotonic() - self._sent_at > self.cfg.lockstep_timeout_s:
            missing = [f"usv_{i + 1}" for i in range(self.plant.n_usv) if not self._answered(i)]
            if not self._observed():
                missing.append(self.cfg.observer_topic)
            self.resends += 1
            self.log.warning(f"step {self.plant.k} (t = {self.plant.t_ns * 1e-9:.2f} s) unanswered by "
                             f"{missing}; re-sending", throttle_duration_sec=5.0)
            self._publish_step()

    def _finish(self) -> None:
        self._done = True
        wall = time.monotonic() - self._t_start
        self.diagnostics_pub.publish(run_complete_report(self.plant.t_ns, run_values(
            self.plant, self.cfg.pacing, wall, self.stale_commands, self.resends, self.rejected_commands)))
        self.get_logger().info(f"run complete: {self.plant.k} steps, {self.plant.t_ns * 1e-9:g} s simulated in "
                               f"{wall:.1f} s wall, stale commands {self.stale_commands}, re-sent steps {self.resends}")
        self.finish(EXIT_OK)  # run() then waits until reliable readers have the last step


def main(argv: list[str] | None = None) -> int:
    return run(SimNode, "sim", argv)


if __name__ == "__main__":
    sys.exit(main())
