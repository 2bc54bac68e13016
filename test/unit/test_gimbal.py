"""The camera's gimbal against the rigid-body UAV's true attitude: CameraConfig.rotation for an ideal (stabilised)
and a rigid mount at non-zero yaw, and the detector's pixel -> world step with the attitude the UAV reports on
/uav/odom, as the camera and detector nodes use it."""

from __future__ import annotations

import math

import numpy as np
import pytest

from hawkeye_common import conversions as cv
from hawkeye_common.appearance import DEFAULT_SEA_RGB, default_hulls
from hawkeye_common.camera_model import pixel_to_ground, project
from hawkeye_perception.detector import ColourDetector
from hawkeye_common.scene import CameraConfig
from hawkeye_sim.renderer import HawkEyeRenderer
from hawkeye_common.flight_plan import FlightPlanConfig
from hawkeye_sim.uav import UavConfig
from hawkeye_sim.uav_rigid_body import RigidBodyUav

HULLS = default_hulls(4)
# Camera axes in the body frame for a nadir mount (x_c = x_b, y_c = -y_b, z_c = -z_b), as camera_model documents.
BODY_CAMERA = np.diag([1.0, -1.0, -1.0])


def _flown_attitude() -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """The rigid-body UAV 2.2 s into the paper's flight plan from 10 m off it (roll 0.099 rad, pitch 0.059 rad):
    position (3,), attitude (3,), velocity (3,), angular velocity (3,)."""
    uav = RigidBodyUav(UavConfig(model="rigid_body", start_xy=[-8.0, 6.0]), FlightPlanConfig())
    for k in range(44):
        uav.step(k * 0.05, 0.05)
    return uav.position, uav.attitude, uav.velocity, uav.angular_velocity


@pytest.mark.parametrize("yaw", [0.0, 0.7, -2.5])
def test_camera_rotation_ideal_gimbal_keeps_only_yaw_rigid_mount_all(yaw: float) -> None:
    attitude = (0.08, -0.05, yaw)
    intr = CameraConfig().intrinsics
    centre = np.array([intr.cx, intr.cy])
    cam_pos = np.array([4.0, -3.0, 30.0])
    rigid = CameraConfig(gimbal_stabilised=False).rotation(attitude)
    ideal = CameraConfig(gimbal_stabilised=True).rotation(attitude)
    # Independent reference: the odometry's body -> map rotation times the fixed mount.
    np.testing.assert_allclose(rigid, cv.rotation_from_euler(*attitude) @ BODY_CAMERA, atol=1e-15)
    np.testing.assert_allclose(ideal, cv.rotation_from_euler(0.0, 0.0, yaw) @ BODY_CAMERA, atol=1e-15)
    # Ideal gimbal: looks straight down, image right along the heading, image up to the UAV's left.
    np.testing.assert_allclose(ideal[:, 2], [0.0, 0.0, -1.0], atol=1e-15)
    np.testing.assert_allclose(ideal[:, 0], [math.cos(yaw), math.sin(yaw), 0.0], atol=1e-15)
    np.testing.assert_allclose(-ideal[:, 1], [-math.sin(yaw), math.cos(yaw), 0.0], atol=1e-15)
    below = cam_pos - np.array([0.0, 0.0, 30.0])
    np.testing.assert_allclose(project(below[None], cam_pos, ideal, intr)[0][0], centre, atol=1e-9)
    # Rigid mount: the image centre is where the body's -z axis meets the water.
    down = -cv.rotation_from_euler(*attitude)[:, 2]
    hit = cam_pos + down * (30.0 / -down[2])
    np.testing.assert_allclose(project(hit[None], cam_pos, rigid, intr)[0][0], centre, atol=1e-9)
    assert np.linalg.norm(hit[:2] - cam_pos[:2]) > 1.5  # the tilt really moves the view


@pytest.mark.parametrize("stabilised", [True, False])
@pytest.mark.parametrize("yaw", [0.0, 0.6])
def test_detector_with_the_reported_rigid_body_attitude(stabilised: bool, yaw: float) -> None:
    position, attitude, velocity, omega = _flown_attitude()
    attitude[2] = yaw  # the controller holds yaw 0; the gimbal and detector must also be right for another yaw
    assert abs(attitude[0]) > 0.09 and abs(attitude[1]) > 0.05
    # What the sim publishes and both nodes read back (camera_node without jitter, detector_node).
    odom = cv.odometry(1_000_000_000, "uav/base_link", position, tuple(attitude), velocity, omega)
    seen = cv.uav_observation(odom)
    np.testing.assert_allclose(seen.attitude, attitude, atol=1e-12)
    cam = CameraConfig(gimbal_stabilised=stabilised)
    r_wc = cam.rotation(seen.attitude)
    intr = cam.intrinsics
    aim = pixel_to_ground(np.array([[intr.cx, intr.cy]]), seen.position, r_wc, intr)[0]
    rng = np.random.default_rng(7)
    states = np.column_stack([aim[0] + np.array([-12.0, -4.0, 5.0, 13.0]), aim[1] + np.array([8.0, -10.0, 11.0, -6.0]),
                              rng.uniform(-math.pi, math.pi, 4)])
    image = HawkEyeRenderer(intr, HULLS, DEFAULT_SEA_RGB).render(seen.position, r_wc, states)
    found = ColourDetector(intr, HULLS, DEFAULT_SEA_RGB).detect(image, seen.position, r_wc)
    for det, state in zip(found, states):
        assert det is not None
        assert math.hypot(det.x - state[0], det.y - state[1]) < 0.01
        assert abs(math.remainder(det.yaw - state[2], 2 * math.pi)) < 0.02
    if not stabilised:
        # The same frame read as if the gimbal were ideal misplaces every hull by about 30 m times the tilt.
        wrong = ColourDetector(intr, HULLS, DEFAULT_SEA_RGB).detect(image, seen.position,
                                                                    CameraConfig().rotation(seen.attitude))
        for det, state in zip(wrong, states):
            assert det is None or math.hypot(det.x - state[0], det.y - state[1]) > 1.0
