"""Per-USV controller node (run in namespace /usv_<i>): from the USV's own pose estimate (`pose`) and its reference
(`reference`), publishes `cmd_vel` (geometry_msgs/Twist) and then `lockstep/ack` (the same Twist, stamped with the
frame it answers), then the sliding surface and the adapted gains R and Pi on
`controller/{sliding_surface,gain_r,gain_pi}` (Vector3Stamped, per world axis; only while somebody subscribes). The
work is hawkeye_control.controller.UsvController: `law` picks the fuzzy adaptive terminal SMC (default) or a baseline
(hawkeye_control.baselines); a USV reported "not seen" is controlled on its dead-reckoned pose for at most
`predict_horizon_s` (0 by default), then commanded to stop with its controller state held (and not published) until
it is seen again; `wave_filter.*` acts on the low-frequency part of the position; with `compensate_latency` (the
launcher's real time) the law acts on the pose and reference predicted to when the command reaches the hull, from the
frame's age (the steady clock since /clock reached its stamp); with `partial_after_s` (the launcher's real time) a
frame whose pose report or reference was lost on the radio is answered without it, and with `silent_after_s` one of
which both were lost. With no inputs for `input_timeout_s` (the planner or the detector gone), it commands a stop
until they come again. Sees no ground truth."""

from __future__ import annotations

import math
import sys
from collections.abc import Hashable, Mapping
from typing import Any

import numpy as np
from geometry_msgs.msg import PoseStamped, Twist, TwistStamped, Vector3Stamped
from trajectory_msgs.msg import MultiDOFJointTrajectory

from hawkeye_common import conversions as cv
from hawkeye_common.config import Params
from hawkeye_common.interfaces import Reference
from hawkeye_common.stage import Answer, Logger, Port, Stage
from hawkeye_common.stage_node import run_stage
from hawkeye_common.topics import CONTROLLER_STATE
from hawkeye_common.usv import ControlPointConfig, HullConfig, SafetyConfig, UsvLimits
from hawkeye_control.baselines import ControlLawConfig
from hawkeye_control.controller import LatencyConfig, Sighting, UsvController, carried_forward
from hawkeye_control.fsmc import FsmcConfig
from hawkeye_control.prediction import LossConfig
from hawkeye_control.wave_filter import WaveFilterConfig


class ControllerStage(Stage):
    name = "controller"

    def __init__(self, params: Params, logger: Logger) -> None:
        super().__init__()
        self.logger = logger
        loss = params.config(LossConfig)
        self.core = UsvController(params.config(FsmcConfig), params.config(ControlLawConfig),
                                  params.config(UsvLimits), params.config(ControlPointConfig),
                                  loss, params.config(WaveFilterConfig, "wave_filter."),
                                  params.config(SafetyConfig, "safety."), params.config(HullConfig, "hull."))
        self.latency = params.config(LatencyConfig)
        self.input_timeout_s = loss.input_timeout_s
        self.partial_after_s = self.latency.partial_after_s
        self.sufficient = frozenset({"reference"})  # it carries the pose report (`own`), which comes before it
        self.silent_after_s = self.latency.silent_after_s
        self._reference: Reference | None = None  # the last one that came, to carry forward when one is lost
        self._acceleration = np.zeros(2)  # the formation's (m/s^2), from the slot velocities of the last two
        self.wants_frame_age = self.latency.compensate_latency
        if self.wants_frame_age:
            logger.info(f"compensating latency: each frame's age + {self.latency.command_delay_s:g} s")
        # Both read from their CDR (hawkeye_common.cdr): rclpy's message objects cost more than the law.
        self.inputs = {"pose": Port("pose", PoseStamped, raw=True, read=cv.pose2d),
                       "reference": Port("reference", MultiDOFJointTrajectory, raw=True, read=cv.reference_from_cdr)}
        # cmd_vel first: the sim takes a step as answered once the ack has come and cmd_vel matches it.
        self.outputs = [Port("cmd_vel", Twist), Port("lockstep/ack", TwistStamped)]
        self.extras = [Port(f"~/{name}", Vector3Stamped) for name in CONTROLLER_STATE.values()]

    def step(self, stamp_ns: int, msgs: Mapping[Hashable, Any]) -> Answer | None:
        latency = self.latency
        delay = self.frame_age_s(stamp_ns) + latency.command_delay_s if latency.compensate_latency else 0.0
        # What was lost on the radio (partial_after_s, silent_after_s): a pose report is in the reference too (its
        # `own`, the planner's copy: None where the camera did not see the USV), the last reference carries
        # forward, and with neither the pose is dead-reckoned.
        ref, last = msgs.get("reference"), self._reference
        if ref is None:
            if last is None or (stamp_ns - last.stamp_ns) * 1e-9 > (self.input_timeout_s or math.inf) + 1e-9:
                self.logger.warning("reference lost and none recent to carry forward", throttle_duration_sec=2.0)
                return None
            ref = carried_forward(last, stamp_ns, self._acceleration)
        else:
            if last is not None and ref.stamp_ns > last.stamp_ns:
                dt = (ref.stamp_ns - last.stamp_ns) * 1e-9
                self._acceleration = (ref.slot_velocity - last.slot_velocity) / dt
            self._reference = ref
        if "pose" in msgs:
            estimate = msgs["pose"]
        elif "reference" in msgs:
            estimate = None if ref.own is None else ref.own[:3]
        else:
            estimate = self.core.dead_reckoned(stamp_ns)
        cmd = self.core.step(stamp_ns, estimate, ref, delay)
        if cmd.sighting is Sighting.LOST:
            self.logger.warning("own USV not seen: stopping", throttle_duration_sec=2.0)
        elif cmd.sighting is Sighting.PREDICTED:
            self.logger.warning("own USV not seen: on its predicted pose", throttle_duration_sec=2.0)
        ack = TwistStamped()
        ack.header.stamp = cv.to_stamp(stamp_ns)
        ack.header.frame_id = "base_link"
        ack.twist.linear.x, ack.twist.angular.z = cmd.v, cmd.w
        out = cmd.internals
        if out is None:
            return Answer([ack.twist, ack])
        return Answer([ack.twist, ack],
                      lambda: [cv.vector_stamped(stamp_ns, getattr(out, key)) for key in CONTROLLER_STATE])

    def timed_out(self) -> list[tuple[int, Any]]:
        return [(0, Twist())]  # stop; no ack: no step was answered


def main(argv: list[str] | None = None) -> int:
    return run_stage(ControllerStage, argv)


if __name__ == "__main__":
    sys.exit(main())
