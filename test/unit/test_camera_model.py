"""Camera model (paper Eq. 1-5) against hand computations and round trips."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from hawkeye_common.camera_model import (
    CameraIntrinsics,
    camera_rotation,
    corner_grid_on_plane,
    corner_grid_to_ground,
    ground_footprint,
    in_view,
    pixel_to_ground,
    project,
    ray_plane_intersection,
)

PAPER = CameraIntrinsics.from_perspective_angle(512, 512, 100.0)


def test_paper_intrinsics() -> None:
    assert PAPER.fx == pytest.approx(214.81, abs=0.01)
    assert PAPER.fy == PAPER.fx
    assert (PAPER.cx, PAPER.cy) == (256.0, 256.0)
    np.testing.assert_allclose(PAPER.K, [[PAPER.fx, 0, 256], [0, PAPER.fy, 256], [0, 0, 1]])


@pytest.mark.parametrize(
    "kwargs",
    [
        dict(width_px=0, height_px=512, fx=1.0, fy=1.0, cx=0.0, cy=0.0),
        dict(width_px=512, height_px=512, fx=-1.0, fy=1.0, cx=0.0, cy=0.0),
        dict(width_px=512, height_px=512, fx=1.0, fy=1.0, cx=float("nan"), cy=0.0),
        dict(width_px=512.0, height_px=512, fx=1.0, fy=1.0, cx=0.0, cy=0.0),
    ],
)
def test_intrinsics_validation(kwargs: dict) -> None:
    with pytest.raises(ValueError):
        CameraIntrinsics(**kwargs)


def test_nadir_rotation_axes() -> None:
    np.testing.assert_allclose(camera_rotation(), [[1, 0, 0], [0, -1, 0], [0, 0, -1]], atol=1e-15)
    for roll, pitch, yaw in [(0.1, -0.2, 2.0), (-0.3, 0.25, -1.0)]:
        r = camera_rotation(roll, pitch, yaw)
        np.testing.assert_allclose(r.T @ r, np.eye(3), atol=1e-12)
        assert np.linalg.det(r) == pytest.approx(1.0)


def test_nadir_centre_and_scale() -> None:
    cam = np.array([3.0, -2.0, 30.0])
    r = camera_rotation()
    pix, depth = project(np.array([[3.0, -2.0, 0.0]]), cam, r, PAPER)
    np.testing.assert_allclose(pix, [[256.0, 256.0]], atol=1e-12)
    np.testing.assert_allclose(depth, [30.0])
    ground = pixel_to_ground(np.array([[256.0, 256.0], [257.0, 256.0], [256.0, 257.0]]), cam, r, PAPER)
    step = 30.0 / PAPER.fx
    # One pixel right is east, one pixel down is south.
    np.testing.assert_allclose(ground, [[3.0, -2.0, 0.0], [3.0 + step, -2.0, 0.0], [3.0, -2.0 - step, 0.0]])


def test_image_up_is_north() -> None:
    cam = np.array([0.0, 0.0, 30.0])
    pix, _ = project(np.array([[0.0, 10.0, 0.0], [10.0, 0.0, 0.0]]), cam, camera_rotation(), PAPER)
    assert pix[0, 1] < 256.0 and pix[0, 0] == pytest.approx(256.0)
    assert pix[1, 0] > 256.0 and pix[1, 1] == pytest.approx(256.0)


def test_footprint_at_30m() -> None:
    cam = np.array([1.0, 2.0, 30.0])
    corners = ground_footprint(cam, camera_rotation(), PAPER)
    side = 512 * 30.0 / PAPER.fx
    assert side == pytest.approx(71.5, abs=0.05)
    h = side / 2.0
    np.testing.assert_allclose(
        corners, [[1 - h, 2 + h, 0], [1 + h, 2 + h, 0], [1 + h, 2 - h, 0], [1 - h, 2 - h, 0]], atol=1e-9
    )


def test_roll_tilts_view_north_by_hand() -> None:
    # Positive roll (right side down, REP-103) turns the belly, and so the view, towards the body's left (+y).
    phi = 0.2
    cam = np.array([0.0, 0.0, 30.0])
    r = camera_rotation(roll=phi)
    centre = pixel_to_ground(np.array([[256.0, 256.0]]), cam, r, PAPER)
    np.testing.assert_allclose(centre, [[0.0, 30.0 * math.tan(phi), 0.0]], atol=1e-9)
    pix, depth = project(np.array([[0.0, 0.0, 0.0]]), cam, r, PAPER)
    # The nadir point is seen phi below the optical axis, at depth 30 cos(phi).
    np.testing.assert_allclose(pix, [[256.0, 256.0 + PAPER.fy * math.tan(phi)]], atol=1e-9)
    np.testing.assert_allclose(depth, [30.0 * math.cos(phi)])


def test_pitch_tilts_view_backwards_by_hand() -> None:
    # Positive pitch is nose down (REP-103), so the belly camera looks backwards (-x).
    theta = 0.15
    cam = np.array([5.0, 1.0, 30.0])
    centre = pixel_to_ground(np.array([[256.0, 256.0]]), cam, camera_rotation(pitch=theta), PAPER)
    np.testing.assert_allclose(centre, [[5.0 - 30.0 * math.tan(theta), 1.0, 0.0]], atol=1e-9)


def test_yaw_turns_image_right_to_heading() -> None:
    psi, d = 0.7, 6.0
    cam = np.array([0.0, 0.0, 30.0])
    pts = np.array([[d * math.cos(psi), d * math.sin(psi), 0.0], [-d * math.sin(psi), d * math.cos(psi), 0.0]])
    pix, _ = project(pts, cam, camera_rotation(yaw=psi), PAPER)
    np.testing.assert_allclose(pix, [[256.0 + PAPER.fx * d / 30.0, 256.0], [256.0, 256.0 - PAPER.fy * d / 30.0]])


def test_general_attitude_against_independent_composition() -> None:
    # Independent construction: rotate the nadir camera axes by the body attitude quaternion q = qz qy qx.
    roll, pitch, yaw = 0.12, -0.08, 1.1

    def quat_axis(axis: int, angle: float) -> np.ndarray:
        q = np.zeros(4)
        q[0] = math.cos(angle / 2)
        q[1 + axis] = math.sin(angle / 2)
        return q

    def qmul(a: np.ndarray, b: np.ndarray) -> np.ndarray:
        w1, v1, w2, v2 = a[0], a[1:], b[0], b[1:]
        return np.concatenate(([w1 * w2 - v1 @ v2], w1 * v2 + w2 * v1 + np.cross(v1, v2)))

    def rotate(q: np.ndarray, v: np.ndarray) -> np.ndarray:
        return qmul(qmul(q, np.concatenate(([0.0], v))), q * [1, -1, -1, -1])[1:]

    q = qmul(qmul(quat_axis(2, yaw), quat_axis(1, pitch)), quat_axis(0, roll))
    axes = np.column_stack([rotate(q, np.array(v, float)) for v in ([1, 0, 0], [0, -1, 0], [0, 0, -1])])
    np.testing.assert_allclose(camera_rotation(roll, pitch, yaw), axes, atol=1e-12)
    cam = np.array([2.0, -3.0, 30.0])
    point = np.array([4.0, 1.0, 0.0])
    p_c = axes.T @ (point - cam)
    expected = [PAPER.fx * p_c[0] / p_c[2] + 256.0, PAPER.fy * p_c[1] / p_c[2] + 256.0]
    pix, _ = project(point[None], cam, camera_rotation(roll, pitch, yaw), PAPER)
    np.testing.assert_allclose(pix[0], expected, atol=1e-9)


def test_round_trip_random_attitudes() -> None:
    rng = np.random.default_rng(7)
    for _ in range(20):
        r = camera_rotation(*rng.uniform(-0.2, 0.2, 2), rng.uniform(-math.pi, math.pi))
        cam = np.array([rng.uniform(-50, 50), rng.uniform(-50, 50), rng.uniform(20, 40)])
        pixels = rng.uniform(0, 512, (50, 2))
        ground = pixel_to_ground(pixels, cam, r, PAPER)
        np.testing.assert_allclose(ground[:, 2], 0.0)
        back, depth = project(ground, cam, r, PAPER)
        np.testing.assert_allclose(back, pixels, atol=1e-8)
        assert np.all(depth > 0)
        points = np.column_stack((rng.uniform(-20, 20, (30, 2)) + cam[:2], np.full(30, 1.5)))
        pix, _ = project(points, cam, r, PAPER)
        np.testing.assert_allclose(pixel_to_ground(pix, cam, r, PAPER, plane_z=1.5), points, atol=1e-8)


def test_rays_that_miss_the_plane_raise() -> None:
    cam = np.array([0.0, 0.0, 30.0])
    with pytest.raises(ValueError, match="do not meet"):
        # Roll 1.2 rad + 50 deg half field of view: the top image edge looks above the horizon.
        pixel_to_ground(np.array([[256.0, 0.0]]), cam, camera_rotation(roll=1.2), PAPER)
    with pytest.raises(ValueError, match="do not meet"):
        pixel_to_ground(np.array([[256.0, 256.0]]), np.array([0.0, 0.0, -1.0]), camera_rotation(), PAPER)
    with pytest.raises(ValueError, match="do not meet"):
        # Pitch of 90 deg: the optical axis is horizontal, parallel to the water.
        pixel_to_ground(np.array([[256.0, 256.0]]), cam, camera_rotation(pitch=math.pi / 2), PAPER)
    with pytest.raises(ValueError, match="shape"):
        pixel_to_ground(np.zeros((3, 3)), cam, camera_rotation(), PAPER)


@settings(max_examples=60, deadline=None)
@given(roll=st.floats(-1.5, 1.5), pitch=st.floats(-1.5, 1.5), yaw=st.floats(-math.pi, math.pi),
       height=st.floats(-5.0, 60.0), r0=st.integers(-20, 530), c0=st.integers(-20, 530), h=st.integers(1, 40),
       w=st.integers(1, 40), plane_z=st.sampled_from([0.0, 1.5]))
def test_corner_grid_is_the_rays_of_its_corners_to_the_bit(roll, pitch, yaw, height, r0, c0, h, w, plane_z) -> None:
    r, cam = camera_rotation(roll, pitch, yaw), np.array([3.0, -7.0, height])
    x, y, valid = corner_grid_on_plane((r0, r0 + h, c0, c0 + w), cam, r, PAPER, plane_z)
    cu, cv = np.meshgrid(np.arange(c0, c0 + w + 1.0), np.arange(r0, r0 + h + 1.0))
    ground, ok = ray_plane_intersection(np.column_stack((cu.ravel(), cv.ravel())), cam, r, PAPER, plane_z)
    assert x.shape == y.shape == valid.shape == (h + 1, w + 1)
    np.testing.assert_array_equal(valid.ravel(), ok)
    np.testing.assert_array_equal(x.ravel()[ok], ground[ok, 0])
    np.testing.assert_array_equal(y.ravel()[ok], ground[ok, 1])
    if ok.all():
        gx, gy = corner_grid_to_ground((r0, r0 + h, c0, c0 + w), cam, r, PAPER, plane_z)
        np.testing.assert_array_equal(gx, x)
        np.testing.assert_array_equal(gy, y)
    else:
        with pytest.raises(ValueError, match="do not meet"):
            corner_grid_to_ground((r0, r0 + h, c0, c0 + w), cam, r, PAPER, plane_z)


def test_in_view_clipping_and_borders() -> None:
    cam = np.array([0.0, 0.0, 30.0])
    h = 256 * 30.0 / PAPER.fx
    points = np.array(
        [
            [0.0, 0.0, 0.0],  # centre, depth 30
            [h - 0.01, 0.0, 0.0],  # just inside the right edge
            [h + 0.01, 0.0, 0.0],  # just outside
            [0.0, 0.0, 20.0],  # depth 10 < near
            [0.0, 0.0, -10.0],  # depth 40 > far
            [0.0, 0.0, 40.0],  # behind the camera
        ]
    )
    mask = in_view(points, cam, camera_rotation(), PAPER, near_m=15.0, far_m=35.0)
    np.testing.assert_array_equal(mask, [True, True, False, False, False, False])
    with pytest.raises(ValueError):
        in_view(points, cam, camera_rotation(), PAPER, near_m=35.0, far_m=15.0)
