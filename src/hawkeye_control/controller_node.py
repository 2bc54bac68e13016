"""Per-USV controller node (run in namespace /usv_<i>): from the USV's own pose estimate (`pose`) and its reference
(`reference`), publishes `cmd_vel` (geometry_msgs/Twist) and then `lockstep/ack` (the same Twist, stamped with the
frame it answers), then the sliding surface and the adapted gains R and Pi on
`controller/{sliding_surface,gain_r,gain_pi}` (Vector3Stamped, per world axis; only while somebody subscribes). The
work is hawkeye_control.controller.ControlLoop over UsvController: `law` picks the fuzzy adaptive terminal SMC
(default) or a baseline (hawkeye_control.baselines); a USV reported "not seen" is controlled on its dead-reckoned pose
for at most `predict_horizon_s` (0 by default), then commanded to stop with its controller state held (and not
published) until it is seen again; `wave_filter.*` acts on the low-frequency part of the position. With `pacing`
realtime its defaults are those of a radio that delays and loses messages (LatencyConfig): the pose report and the
reference are subscribed best effort; `compensate_latency`: the law and the safety layers act on the hulls predicted
to when the command reaches its hull, from the frame's age (the steady clock since /clock reached its stamp);
`partial_after_s`: a frame whose pose report or reference was lost on the radio is answered without it, and again
with it if it comes late; `blind_after_s`: a frame of which nothing came is commanded on the dead-reckoned pose
(cmd_vel only: no ack, no step answered). With no inputs for `input_timeout_s` (the planner or the detector gone), it
commands a stop until they come again. Sees no ground truth."""

from __future__ import annotations

import sys
from collections.abc import Hashable, Mapping
from typing import Any

from geometry_msgs.msg import PoseStamped, Twist, TwistStamped, Vector3Stamped
from trajectory_msgs.msg import MultiDOFJointTrajectory

from hawkeye_common import conversions as cv
from hawkeye_common.config import PacingConfig, Params
from hawkeye_common.stage import Answer, Logger, Port, Stage
from hawkeye_common.stage_node import run_stage
from hawkeye_common.topics import CONTROLLER_STATE, RADIO_QOS, STATE_QOS
from hawkeye_common.usv import ControlPointConfig, HullConfig, SafetyConfig, UsvLimits
from hawkeye_control.baselines import ControlLawConfig
from hawkeye_control.controller import LOST, Command, ControlLoop, LatencyConfig, Sighting, UsvController
from hawkeye_control.fsmc import FsmcConfig
from hawkeye_control.input_loss import InputLossPolicy
from hawkeye_control.prediction import LossConfig
from hawkeye_control.wave_filter import WaveFilterConfig


class ControllerStage(Stage):
    name = "controller"

    def __init__(self, params: Params, logger: Logger) -> None:
        super().__init__()
        self.logger = logger
        radio = RADIO_QOS if params.config(PacingConfig).pacing == "realtime" else STATE_QOS
        loss = params.config(LossConfig)
        core = UsvController(params.config(FsmcConfig), params.config(ControlLawConfig), params.config(UsvLimits),
                             params.config(ControlPointConfig), loss, params.config(WaveFilterConfig, "wave_filter."),
                             params.config(SafetyConfig, "safety."), params.config(HullConfig, "hull."))
        self.latency = params.config(LatencyConfig)
        # The reference carries the pose report (`own`), which comes before it: it suffices for a step.
        self.policy = InputLossPolicy(self.latency.partial_after_s, self.latency.blind_after_s,
                                      frozenset({"reference"}), loss.input_timeout_s, self.blind, self.timed_out)
        # A frame stepped in part is stepped again when the rest comes late: only with partial steps.
        self.loop = ControlLoop(core, loss.input_timeout_s, corrections=self.latency.partial_after_s > 0.0)
        if self.latency.compensate_latency:
            logger.info(f"compensating latency: each frame's age + {self.latency.command_delay_s:g} s")
        # Both read from their CDR (hawkeye_common.cdr): rclpy's message objects cost more than the law.
        self.inputs = {"pose": Port("pose", PoseStamped, radio, raw=True, read=cv.pose2d),
                       "reference": Port("reference", MultiDOFJointTrajectory, radio, raw=True,
                                         read=cv.reference_from_cdr)}
        # cmd_vel first: the sim takes a step as answered once the ack has come and cmd_vel matches it.
        self.outputs = [Port("cmd_vel", Twist), Port("lockstep/ack", TwistStamped)]
        self.extras = [Port(f"~/{name}", Vector3Stamped) for name in CONTROLLER_STATE.values()]

    def _delay_s(self, stamp_ns: int) -> float:
        """When after the frame's time its command reaches the hull (0 without latency compensation)."""
        latency = self.latency
        return self.frame_age_s(stamp_ns) + latency.command_delay_s if latency.compensate_latency else 0.0

    def step(self, stamp_ns: int, msgs: Mapping[Hashable, Any]) -> Answer | None:
        cmd = self.loop.step(stamp_ns, self._delay_s(stamp_ns), msgs.get("reference", LOST), msgs.get("pose", LOST))
        if cmd is None:
            self.logger.warning("reference lost and none recent to carry forward", throttle_duration_sec=2.0)
            return None
        self._say(cmd)
        ack = TwistStamped()
        ack.header.stamp = cv.to_stamp(stamp_ns)
        ack.header.frame_id = "base_link"
        ack.twist = _twist(cmd)
        out = cmd.internals
        if out is None:
            return Answer([ack.twist, ack])
        return Answer([ack.twist, ack],
                      lambda: [cv.vector_stamped(stamp_ns, getattr(out, key)) for key in CONTROLLER_STATE])

    def blind(self, stamp_ns: int) -> list[tuple[int, Any]]:
        """cmd_vel for a frame of which nothing came, worked out without a step (InputLossPolicy)."""
        cmd = self.loop.blind(stamp_ns, self._delay_s(stamp_ns))
        if cmd is None:
            return []
        self._say(cmd)
        return [(0, _twist(cmd))]  # cmd_vel alone: no frame's inputs were answered

    def _say(self, cmd: Command) -> None:
        if cmd.sighting is Sighting.LOST:
            self.logger.warning("own USV not seen: stopping", throttle_duration_sec=2.0)
        elif cmd.sighting is Sighting.PREDICTED:
            self.logger.warning("own USV not seen: on its predicted pose", throttle_duration_sec=2.0)

    def timed_out(self) -> list[tuple[int, Any]]:
        """The safe state while no inputs come (InputLossPolicy): stop; no ack, as no step was answered."""
        return [(0, Twist())]


def _twist(cmd: Command) -> Twist:
    twist = Twist()
    twist.linear.x, twist.angular.z = cmd.v, cmd.w
    return twist


def main(argv: list[str] | None = None) -> int:
    return run_stage(ControllerStage, argv)


if __name__ == "__main__":
    sys.exit(main())
