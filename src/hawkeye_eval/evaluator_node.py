"""Evaluator node: records ground truth, perception estimates and commands per sim step (acknowledging each complete
step on `evaluator/step_done`) and, when the sim reports the end of the run on /diagnostics, writes the run's
metrics as JSON (`output`) and ends. Anything on the domain can publish that report, so it is believed only once it
has stood for REPORT_SETTLE_S of wall time with no later step completing, and refused when it is stamped more than
REPORT_LEAD_S after the newest step or while another report is pending. It is the only consumer of ground truth
besides the camera simulation and the recorder."""

from __future__ import annotations

import json
import math
import sys
import time
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path

from diagnostic_msgs.msg import DiagnosticArray
from geometry_msgs.msg import PoseStamped, TwistStamped
from nav_msgs.msg import Odometry
from rclpy.clock import Clock, ClockType
from std_msgs.msg import Header

from hawkeye_common import conversions as cv
from hawkeye_common import topics
from hawkeye_common.config import Params, param, require, require_positive
from hawkeye_common.diagnostics import run_complete_values
from hawkeye_common.node_main import EXIT_FAILURE, EXIT_OK, HawkeyeNode, run
from hawkeye_common.ros_params import NodeParams
from hawkeye_common.stage_runner import MALFORMED
from hawkeye_planner.formation import FormationConfig
from hawkeye_common.usv import UsvLimits
from hawkeye_eval.evaluate import DEFAULT_BAND_M, IncompleteRun, StepTables, evaluate_run

REPORT_SETTLE_S = 0.5  # wall time a run-complete report must stand, no later step completing, before it is believed
REPORT_LEAD_S = 0.5  # how far past the newest step a run-complete report may be stamped (its step may come after it)
# Why a run-complete report was refused (counted on /diagnostics under the topic /diagnostics).
REPORT_AHEAD = "run complete stamped ahead of the run"
REPORT_PENDING = "run complete while another is pending"
REPORT_OVERTAKEN = "run complete followed by a later step"


@dataclass(frozen=True)
class EvaluatorConfig:
    output: str = param("", "path of the metrics JSON written at the end of the run")
    band_m: float = param(DEFAULT_BAND_M, "formation error band of the headline convergence time", "m")
    completion_timeout_s: float = param(10.0, "wall time to wait for the last samples after the sim ended", "s")

    def __post_init__(self) -> None:
        require(bool(self.output), "output", "must name the metrics JSON file")
        require_positive(self, "band_m", "completion_timeout_s")


def configure(params: Params) -> tuple[EvaluatorConfig, FormationConfig, UsvLimits]:
    """The evaluator node's settings, the formation it scores and the hulls' limits (all it declares)."""
    return params.config(EvaluatorConfig), params.config(FormationConfig, "formation."), params.config(UsvLimits)


class EvaluatorNode(HawkeyeNode):
    def __init__(self, **kwargs) -> None:
        super().__init__("evaluator", **kwargs)
        self.cfg, self.formation, self.limits = configure(NodeParams(self))
        n = self.n = self.formation.n_usv
        self.tables = StepTables(n)
        self.sim_report: dict[str, str] | None = None
        self.final_stamp: int | None = None
        self._deadline = math.inf
        self._reported_at = 0.0  # monotonic s
        # Odometries and poses are read from their CDR (hawkeye_common.cdr): rclpy's messages cost more than the
        # tables.
        self.create_subscription(Odometry, topics.UAV_ODOM, self._on_uav, topics.STATE_QOS, raw=True)
        for i in range(n):
            self.create_subscription(Odometry, topics.ground_truth(i + 1), lambda m, i=i: self._on_gt(i, m),
                                     topics.STATE_QOS, raw=True)
            self.create_subscription(PoseStamped, topics.pose(i + 1), lambda m, i=i: self._on_pose(i, m),
                                     topics.STATE_QOS, raw=True)
            self.create_subscription(TwistStamped, topics.ack(i + 1), lambda m, i=i: self._on_ack(i, m),
                                     topics.STATE_QOS)
        self.create_subscription(DiagnosticArray, topics.DIAGNOSTICS, self._on_diag, 10)
        self._got: dict[int, set[tuple]] = {}
        # With the sim's `observer_topic` set to this, lockstep also waits until this node has the whole step, so
        # the metrics never depend on how early its subscriptions were matched.
        self.done_pub = self.create_counted_publisher(Header, topics.EVALUATOR_DONE, topics.STATE_QOS)
        # Steady clock: sim time stops when the sim ends, and that is when this timer matters.
        self.create_timer(0.1, self._check_complete, clock=Clock(clock_type=ClockType.STEADY_TIME))

    def _received(self, stamp: int, key: tuple) -> None:
        """Note that `key` of step `stamp` arrived; once all of the step has, tell the sim (every time, so that a
        re-sent step is acknowledged again)."""
        got = self._got.setdefault(stamp, set())
        got.add(key)
        if len(got) == 1 + 3 * self.n:
            self.done_pub.publish(Header(stamp=cv.to_stamp(stamp)))
            self.trace.end(stamp)
            if self.final_stamp is not None and stamp > self.final_stamp:  # the run went on: that was not its end
                self.refuse(topics.DIAGNOSTICS, REPORT_OVERTAKEN,
                            f"stamped {self.final_stamp * 1e-9:.3f} s, then a whole step at {stamp * 1e-9:.3f} s")
                self.final_stamp = self.sim_report = None
                self._deadline = math.inf

    def _take(self, topic: str, take: Callable[[], int], key: tuple) -> None:
        """Put a message into the tables (`take` returns its stamp) and note its arrival; a malformed one is
        refused (counted on /diagnostics, logged) and dropped."""
        try:
            stamp = take()
        except ValueError as exc:  # conversions.MessageError, cdr.CdrError
            self.refuse(topic, MALFORMED, str(exc))
            return
        self._received(stamp, key)

    def _on_uav(self, data: bytes) -> None:
        self._take("/" + topics.UAV_ODOM, lambda: self.tables.take_uav(data), ("uav",))

    def _on_gt(self, i: int, data: bytes) -> None:
        self._take("/" + topics.ground_truth(i + 1), lambda: self.tables.take_ground_truth(i, data), ("gt", i))

    def _on_pose(self, i: int, data: bytes) -> None:
        self._take("/" + topics.pose(i + 1), lambda: self.tables.take_pose(i, data), ("pose", i))

    def _on_ack(self, i: int, msg: TwistStamped) -> None:
        self._received(self.tables.take_ack(i, msg), ("ack", i))

    def _on_diag(self, msg: DiagnosticArray) -> None:
        report = run_complete_values(msg)
        if report is None or (self.final_stamp is not None and report[0] == self.final_stamp):
            return
        stamp, values = report
        newest = max(self._got, default=None)  # the newest step received
        reason = (REPORT_PENDING if self.final_stamp is not None
                  else REPORT_AHEAD if newest is None or stamp > newest + round(REPORT_LEAD_S * 1e9)
                  else None)
        if reason is not None:
            self.refuse(topics.DIAGNOSTICS, reason, f"stamped {stamp * 1e-9:.3f} s")
            return
        self.final_stamp, self.sim_report = stamp, values
        self._reported_at = time.monotonic()
        self._deadline = self._reported_at + self.cfg.completion_timeout_s

    def _complete(self) -> bool:
        return len(self._got.get(self.final_stamp, ())) == 1 + 3 * self.n

    def _check_complete(self) -> None:
        if self.sim_report is None:
            return
        now = time.monotonic()
        timed_out = now > self._deadline
        if not ((self._complete() and now - self._reported_at >= REPORT_SETTLE_S) or timed_out):
            return
        try:
            summary = evaluate_run(self.tables, self.final_stamp, self.sim_report, self.formation.slots,
                                   self.cfg.band_m, self.limits)
        except IncompleteRun as exc:
            self.get_logger().error(f"{exc}: metrics not written")
            self.finish(EXIT_FAILURE)
            return
        out = Path(self.cfg.output)
        out.parent.mkdir(parents=True, exist_ok=True)
        out.write_text(json.dumps(summary, indent=2) + "\n")
        self.get_logger().info(f"metrics of {summary['steps']} steps written to {out}")
        self.finish(EXIT_OK)


def main(argv: list[str] | None = None) -> int:
    return run(EvaluatorNode, "evaluator", argv)


if __name__ == "__main__":
    sys.exit(main())
