"""Hawk-eye renderer: area coverage, centroids and colours against the analytic hull geometry."""

from __future__ import annotations

import math

import numpy as np
import pytest

from hawkeye_perception.camera_model import CameraIntrinsics, camera_rotation, project
from hawkeye_perception.appearance import HullAppearance, default_hulls
from hawkeye_sim.renderer import HawkEyeRenderer, HullCoverage

INTR = CameraIntrinsics.from_perspective_angle(512, 512, 100.0)
CAM = np.array([3.0, -2.0, 30.0])
SEA = (28, 72, 118)
HULL = HullAppearance(body_rgb=(220, 40, 40))
PX_PER_M = INTR.fx / 30.0


def random_states(rng: np.random.Generator, n: int, half_extent_m: float = 25.0) -> np.ndarray:
    return np.column_stack(
        (
            CAM[0] + rng.uniform(-half_extent_m, half_extent_m, n),
            CAM[1] + rng.uniform(-half_extent_m, half_extent_m, n),
            rng.uniform(-math.pi, math.pi, n),
        )
    )


def centroid(cov: HullCoverage, weights: np.ndarray) -> np.ndarray:
    rows, cols = np.indices(weights.shape)
    total = weights.sum()
    return np.array(
        [((cols + cov.col0 + 0.5) * weights).sum() / total, ((rows + cov.row0 + 0.5) * weights).sum() / total]
    )


def shoelace(poly: np.ndarray) -> float:
    x, y = poly[:, 0], poly[:, 1]
    return 0.5 * abs(float(np.dot(x, np.roll(y, -1)) - np.dot(y, np.roll(x, -1))))


def test_total_coverage_is_true_area() -> None:
    renderer = HawkEyeRenderer(INTR, [HULL], SEA)
    rng = np.random.default_rng(11)
    true_area = HULL.length_m * HULL.beam_m * PX_PER_M**2
    for state in random_states(rng, 40):
        cov = renderer.coverage(CAM, camera_rotation(), state[None])[0]
        assert cov is not None
        area = float((cov.body + cov.marker).sum())
        assert abs(area / true_area - 1.0) < 0.005
        marker_area = float(cov.marker.sum())
        assert abs(marker_area / (HULL.marker_fraction * true_area) - 1.0) < 0.01


def test_axis_aligned_hulls_are_resolved() -> None:
    # Yaw 0 and 90 deg put edges parallel to pixel rows, the worst case of a regular sample grid.
    renderer = HawkEyeRenderer(INTR, [HULL], SEA)
    rng = np.random.default_rng(5)
    true_area = HULL.length_m * HULL.beam_m * PX_PER_M**2
    for k in range(20):
        state = np.array([CAM[0] + rng.uniform(-5, 5), CAM[1] + rng.uniform(-5, 5), (k % 4) * math.pi / 2])
        cov = renderer.coverage(CAM, camera_rotation(), state[None])[0]
        assert abs(float((cov.body + cov.marker).sum()) / true_area - 1.0) < 0.005
        pix, _ = project(np.array([[state[0], state[1], 0.0]]), CAM, camera_rotation(), INTR)
        assert np.linalg.norm(centroid(cov, cov.body + cov.marker) - pix[0]) < 0.02


def test_coverage_centroid_is_projected_centre() -> None:
    renderer = HawkEyeRenderer(INTR, [HULL], SEA)
    rng = np.random.default_rng(3)
    for state in random_states(rng, 40):
        cov = renderer.coverage(CAM, camera_rotation(), state[None])[0]
        x, y, yaw = state
        pix, _ = project(np.array([[x, y, 0.0]]), CAM, camera_rotation(), INTR)
        assert np.linalg.norm(centroid(cov, cov.body + cov.marker) - pix[0]) < 0.02
        # The bow marker spans the front 30 %: its centre is 0.35 L ahead of the hull centre.
        ahead = 0.5 * HULL.length_m * (1.0 - HULL.marker_fraction)
        bow, _ = project(np.array([[x + ahead * math.cos(yaw), y + ahead * math.sin(yaw), 0.0]]), CAM,
                         camera_rotation(), INTR)
        assert np.linalg.norm(centroid(cov, cov.marker) - bow[0]) < 0.04


def test_image_colours_interior_and_background() -> None:
    renderer = HawkEyeRenderer(INTR, [HULL], SEA)
    state = np.array([[CAM[0] + 4.3, CAM[1] - 7.1, 0.6]])
    image = renderer.render(CAM, camera_rotation(), state)
    assert image.shape == (512, 512, 3) and image.dtype == np.uint8
    cov = renderer.coverage(CAM, camera_rotation(), state)[0]
    h, w = cov.body.shape
    box = image[cov.row0 : cov.row0 + h, cov.col0 : cov.col0 + w]
    full_body = cov.body == 1.0
    full_marker = cov.marker == 1.0
    assert full_body.sum() > 30 and full_marker.sum() > 10
    np.testing.assert_array_equal(box[full_body], np.broadcast_to(HULL.body_rgb, (full_body.sum(), 3)))
    np.testing.assert_array_equal(box[full_marker], np.broadcast_to(HULL.marker_rgb, (full_marker.sum(), 3)))
    # Blend rule: sea + sum of coverage * (colour - sea), rounded.
    expected = np.rint(
        np.asarray(SEA)
        + cov.body[..., None] * (np.asarray(HULL.body_rgb) - SEA)
        + cov.marker[..., None] * (np.asarray(HULL.marker_rgb) - SEA)
    )
    np.testing.assert_array_equal(box, expected.astype(np.uint8))
    outside = np.ones((512, 512), dtype=bool)
    outside[cov.row0 : cov.row0 + h, cov.col0 : cov.col0 + w] = (cov.body + cov.marker) == 0.0
    np.testing.assert_array_equal(image[outside], np.broadcast_to(SEA, (outside.sum(), 3)))


def test_area_from_image_pixels() -> None:
    # With sea black, body pure red and marker pure green, the image channels are the coverage fractions.
    hull = HullAppearance(body_rgb=(255, 0, 0), marker_rgb=(0, 255, 0))
    renderer = HawkEyeRenderer(INTR, [hull], (0, 0, 0))
    rng = np.random.default_rng(8)
    true_area = hull.length_m * hull.beam_m * PX_PER_M**2
    for state in random_states(rng, 10):
        image = renderer.render(CAM, camera_rotation(), state[None]).astype(float) / 255.0
        assert abs((image[..., 0].sum() + image[..., 1].sum()) / true_area - 1.0) < 0.005


def test_tilted_camera_area_matches_projected_quad() -> None:
    renderer = HawkEyeRenderer(INTR, [HULL], SEA)
    rng = np.random.default_rng(21)
    for _ in range(10):
        r = camera_rotation(*rng.uniform(-0.3, 0.3, 2), rng.uniform(-math.pi, math.pi))
        state = random_states(rng, 1, half_extent_m=12.0)
        cov = renderer.coverage(CAM, r, state)[0]
        corners, _ = project(HULL.corners(*state[0]), CAM, r, INTR)
        # A homography maps the hull rectangle to the quad through its projected corners.
        assert abs(float((cov.body + cov.marker).sum()) / shoelace(corners) - 1.0) < 0.005


def test_hull_outside_is_skipped_and_border_is_clipped() -> None:
    renderer = HawkEyeRenderer(INTR, [HULL], SEA)
    half = 256 / PX_PER_M
    far = np.array([[CAM[0] + half + 5.0, CAM[1], 0.0]])
    assert renderer.coverage(CAM, camera_rotation(), far) == [None]
    image = renderer.render(CAM, camera_rotation(), far)
    np.testing.assert_array_equal(image, np.broadcast_to(SEA, image.shape))
    # Half the hull beyond the right border.
    edge = np.array([[CAM[0] + half, CAM[1], 0.0]])
    cov = renderer.coverage(CAM, camera_rotation(), edge)[0]
    assert cov.col0 + cov.body.shape[1] == 512
    area = float((cov.body + cov.marker).sum())
    assert area == pytest.approx(0.5 * HULL.length_m * HULL.beam_m * PX_PER_M**2, rel=0.01)
    assert cov.marker.sum() == 0.0  # the bow (east) is the half beyond the border
    assert renderer.render(CAM, camera_rotation(), edge).shape == (512, 512, 3)


def test_later_hull_hides_earlier() -> None:
    hulls = default_hulls(2)
    renderer = HawkEyeRenderer(INTR, hulls, SEA)
    state = np.array([CAM[0] + 1.3, CAM[1] + 2.2, 0.4])
    both = renderer.render(CAM, camera_rotation(), np.array([state, state]))
    only_second = HawkEyeRenderer(INTR, [hulls[1]], SEA).render(CAM, camera_rotation(), state[None])
    np.testing.assert_array_equal(both, only_second)


def test_touching_hulls_share_edge_pixels_without_double_counting() -> None:
    hulls = default_hulls(2)
    renderer = HawkEyeRenderer(INTR, hulls, SEA)
    states = np.array([[CAM[0], CAM[1], 0.3], [CAM[0], CAM[1], 0.3]])
    states[1, :2] += hulls[0].beam_m * np.array([-math.sin(0.3), math.cos(0.3)])  # side by side, touching
    cov = renderer.coverage(CAM, camera_rotation(), states)
    true_area = hulls[0].length_m * hulls[0].beam_m * PX_PER_M**2
    for c in cov:
        assert abs(float((c.body + c.marker).sum()) / true_area - 1.0) < 0.005
    total = np.zeros((512, 512))
    for c in cov:
        h, w = c.body.shape
        total[c.row0 : c.row0 + h, c.col0 : c.col0 + w] += c.body + c.marker
    assert total.max() <= 1.0 + 1e-12


def test_render_is_deterministic_and_reuses_no_stale_state() -> None:
    renderer = HawkEyeRenderer(INTR, default_hulls(4), SEA)
    states = random_states(np.random.default_rng(2), 4)
    first = renderer.render(CAM, camera_rotation(), states)
    renderer.render(CAM, camera_rotation(), random_states(np.random.default_rng(9), 4))
    np.testing.assert_array_equal(renderer.render(CAM, camera_rotation(), states), first)


def test_validation() -> None:
    with pytest.raises(ValueError, match="body_rgb"):
        HullAppearance(body_rgb=(300, 0, 0))
    with pytest.raises(ValueError, match="marker_fraction"):
        HullAppearance(body_rgb=(200, 0, 0), marker_fraction=1.0)
    with pytest.raises(ValueError, match="differ"):
        HullAppearance(body_rgb=(255, 255, 255))
    with pytest.raises(ValueError, match="supersample"):
        HawkEyeRenderer(INTR, [HULL], SEA, supersample=0)
    renderer = HawkEyeRenderer(INTR, [HULL], SEA)
    with pytest.raises(ValueError, match="usv_states"):
        renderer.render(CAM, camera_rotation(), np.zeros((2, 3)))
