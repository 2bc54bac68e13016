"""Per-USV controller node (run in namespace /usv_<i>): from the USV's own pose estimate (`pose`) and its
reference (`reference`), publishes `cmd_vel` (geometry_msgs/Twist) and then `lockstep/ack` (the same Twist,
stamped with the frame it answers), then the sliding surface and the adapted gains R and Pi on
`controller/{sliding_surface,gain_r,gain_pi}` (Vector3Stamped, per world axis). `law` picks the fuzzy adaptive
terminal SMC (default) or a baseline (hawkeye_control.baselines), which publishes its surface and fixed gains
there. A USV reported "not seen" is controlled on its dead-reckoned pose for at most `predict_horizon_s`
(hawkeye_control.prediction; 0 by default), then commanded to stop with its controller state held (and not
published) until it is seen again. With `wave_filter.peak_period_s` > 0 it acts on the low-frequency part of the
position, and `wave_filter.surge_compensation` takes part of the waves' motion along the heading off the speed
command (hawkeye_control.wave_filter). Sees no ground truth."""

from __future__ import annotations

import sys

from geometry_msgs.msg import PoseStamped, Twist, TwistStamped, Vector3Stamped
from trajectory_msgs.msg import MultiDOFJointTrajectory

from hawkeye_common import conversions as cv
from hawkeye_common.lockstep import OutputCache, StampJoin
from hawkeye_common.node_main import HawkeyeNode, run
from hawkeye_common.ros_params import declare_config
from hawkeye_common.topics import CONTROLLER_STATE, STATE_QOS
from hawkeye_common.usv import ControlPointConfig, UsvLimits
from hawkeye_control.baselines import ControlLawConfig, make_controller
from hawkeye_control.fsmc import FsmcConfig
from hawkeye_control.prediction import LossConfig, PosePredictor
from hawkeye_control.wave_filter import WaveFilterConfig


class ControllerNode(HawkeyeNode):
    def __init__(self, **kwargs) -> None:
        super().__init__("controller", **kwargs)
        self.cfg = declare_config(self, FsmcConfig)
        self.law = declare_config(self, ControlLawConfig)
        self.limits = declare_config(self, UsvLimits)
        self.core = make_controller(self.cfg, self.law, self.limits, declare_config(self, ControlPointConfig).lookahead_m)
        self.predictor = PosePredictor(declare_config(self, LossConfig),
                                       declare_config(self, WaveFilterConfig, "wave_filter."))
        # cmd_vel first: the sim takes a step as answered once the ack has come and cmd_vel matches it.
        self.out = OutputCache([self.create_publisher(Twist, "cmd_vel", STATE_QOS),
                                self.create_publisher(TwistStamped, "lockstep/ack", STATE_QOS)])
        # After the ack, off the lockstep's critical path.
        self.state_pubs = {key: self.create_publisher(Vector3Stamped, f"~/{name}", STATE_QOS)
                           for key, name in CONTROLLER_STATE.items()}
        self._prev_stamp: int | None = None
        self.join = StampJoin(["pose", "reference"], self._control, self.out.publish)
        self.create_subscription(PoseStamped, "pose", lambda m: self._on("pose", m), STATE_QOS)
        self.create_subscription(MultiDOFJointTrajectory, "reference", lambda m: self._on("reference", m), STATE_QOS)

    def _on(self, key: str, msg) -> None:
        self.join.add(key, cv.to_ns(msg.header.stamp), msg)

    def _control(self, stamp_ns: int, msgs: dict) -> None:
        try:
            pose = cv.pose2d(msgs["pose"])
            ref = cv.reference(msgs["reference"])
        except cv.MessageError as exc:
            self.get_logger().warn(f"inputs at {stamp_ns * 1e-9:.3f} s dropped: {exc}", throttle_duration_sec=1.0)
            return
        dt = 0.0 if self._prev_stamp is None else (stamp_ns - self._prev_stamp) * 1e-9
        self._prev_stamp = stamp_ns
        ack = TwistStamped()
        ack.header.stamp = cv.to_stamp(stamp_ns)
        ack.header.frame_id = "base_link"
        out = None
        seen = pose is not None
        pose = self.predictor.pose(pose, dt)
        if pose is None:
            self.get_logger().warn("own USV not seen: stopping", throttle_duration_sec=2.0)
        else:
            if not seen:
                self.get_logger().warn("own USV not seen: on its predicted pose", throttle_duration_sec=2.0)
            out = self.core.step(dt, pose, ref.point, ref.velocity, ref.intercept)
            v = self.predictor.compensated_speed(out.v, self.limits.v_min_mps, self.limits.v_max_mps,
                                                 saturated=out.saturated)
            ack.twist.linear.x, ack.twist.angular.z = v, out.w
            self.predictor.commanded(v, out.w)
        self.out.set([ack.twist, ack])
        if out is not None:
            for key, value in (("S", out.S), ("R", out.R), ("Pi", out.Pi)):
                self.state_pubs[key].publish(cv.vector_stamped(stamp_ns, value))


def main(argv: list[str] | None = None) -> int:
    return run(ControllerNode, "controller", argv)


if __name__ == "__main__":
    sys.exit(main())
