"""Hawk-eye renderer: area coverage, centroids and colours against the analytic hull geometry."""

from __future__ import annotations

import math

import numpy as np
import pytest

from hawkeye_common.camera_model import CameraIntrinsics, camera_rotation, project
from hawkeye_common.appearance import HullAppearance, default_hulls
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


# --- camera effects: motion blur, occluder, float radiance -----------------------------------------------------
from hawkeye_sim.occluder import Occluder  # noqa: E402
from hawkeye_sim.renderer import Exposure  # noqa: E402


def test_radiance_without_effects_is_the_plain_render() -> None:
    renderer = HawkEyeRenderer(INTR, default_hulls(4), SEA)
    states = random_states(np.random.default_rng(4), 4)
    plain = renderer.render(CAM, camera_rotation(), states).astype(int)
    radiance = renderer.render_radiance(CAM, camera_rotation(), states)
    assert radiance.dtype == np.float32
    # float32 against float64 blending: the same image but for a rare rounding tie.
    diff = np.abs(np.rint(radiance).astype(int) - plain)
    assert diff.max() <= 1 and np.count_nonzero(diff) <= 5


def test_motion_blur_of_a_moving_edge_is_the_analytic_ramp() -> None:
    """A hull moving at v along its axis for an exposure T: a water point at distance X ahead of the bow's
    mid-exposure position is covered for the time fraction clip(1/2 - X / (v T), 0, 1), a linear ramp of length
    v T; a pixel's coverage is that ramp averaged over the pixel (computed here by quadrature)."""
    hull = HullAppearance(body_rgb=(255, 0, 0), marker_rgb=(0, 255, 0))
    renderer = HawkEyeRenderer(INTR, [hull], (0, 0, 0))
    v, exposure = 8.0, 0.1  # a 0.8 m ramp: 5.7 px
    state = np.array([[CAM[0] + 0.3, CAM[1] + 0.37, 0.0]])  # yaw 0: moving east, edges along the columns
    cov = renderer.coverage(CAM, camera_rotation(), state, Exposure(exposure, np.array([[v, 0.0, 0.0]]),
                                                                     np.zeros(3)))[0]
    total = cov.body + cov.marker
    px = 30.0 / INTR.fx  # ground size of a pixel at nadir (m)
    bow = state[0, 0] + 0.5 * hull.length_m
    rows = slice(3, total.shape[0] - 3)  # rows well inside the beam
    cols = np.arange(total.shape[1])
    x_left = CAM[0] + (cov.col0 + cols - 256.0) * px  # ground x of each column's left edge
    quad = (np.arange(200) + 0.5) / 200.0
    ramp = np.clip(0.5 - (x_left[:, None] + quad[None, :] * px - bow) / (v * exposure), 0.0, 1.0).mean(axis=1)
    ahead = x_left > bow - v * exposure  # the columns around the leading edge's ramp
    measured = total[rows][:, ahead].mean(axis=0)
    np.testing.assert_allclose(measured, ramp[ahead], atol=0.02)
    assert np.ptp(total[rows][:, ahead], axis=0).max() < 0.12  # stratified in time: little noise between rows
    # Blur keeps the area, and the coverage centroid is the mid-exposure (stamp) position.
    true_area = hull.length_m * hull.beam_m * PX_PER_M**2
    assert float(total.sum()) == pytest.approx(true_area, rel=0.005)
    pix, _ = project(np.array([[state[0, 0], state[0, 1], 0.0]]), CAM, camera_rotation(), INTR)
    assert np.linalg.norm(centroid(cov, total) - pix[0]) < 0.05


def test_a_moving_camera_blurs_like_a_hull_moving_the_other_way() -> None:
    renderer = HawkEyeRenderer(INTR, [HULL], SEA)
    state = np.array([[CAM[0] - 4.2, CAM[1] + 6.1, 0.7]])
    moving_hull = renderer.coverage(CAM, camera_rotation(), state,
                                    Exposure(0.05, np.array([[3.0, -2.0, 0.0]]), np.zeros(3)))[0]
    moving_cam = renderer.coverage(CAM, camera_rotation(), state,
                                   Exposure(0.05, np.zeros((1, 3)), np.array([-3.0, 2.0, 0.0])))[0]
    assert (moving_hull.row0, moving_hull.col0) == (moving_cam.row0, moving_cam.col0)
    np.testing.assert_allclose(moving_cam.body + moving_cam.marker, moving_hull.body + moving_hull.marker,
                               atol=1.0 / 64 + 1e-12)
    # A zero exposure is no blur at all.
    still = renderer.coverage(CAM, camera_rotation(), state, Exposure(0.0, np.ones((1, 3)), np.ones(3)))[0]
    np.testing.assert_array_equal(still.body, renderer.coverage(CAM, camera_rotation(), state)[0].body)


BRIDGE = Occluder(np.array([[1.0, -40.0], [3.0, -40.0], [3.0, 40.0], [1.0, 40.0]]), 4.0, (70, 70, 75))


def test_occluder_covers_its_projected_area_and_hides_what_is_under_it() -> None:
    renderer = HawkEyeRenderer(INTR, [HULL], SEA)
    occ = renderer.occluder_coverage(CAM, camera_rotation(), BRIDGE)
    # A 2 m wide deck 4 m up seen from 30 m: 2 m * fx / 26 m wide in the image, across the whole image height.
    width_px = 2.0 * INTR.fx / 26.0
    assert float(occ.fraction.sum()) == pytest.approx(width_px * 512, rel=0.005)
    assert occ.fraction.max() == 1.0 and occ.fraction.min() == 0.0
    # From the camera the deck hides the water from x = C + (1 - C) 30 / 26 (similar triangles) to x = C = 3 m.
    edge = CAM[0] + (1.0 - CAM[0]) * 30.0 / 26.0
    for visible_m in (0.0, 0.5, 1.3):
        state = np.array([[edge + 1.0 - visible_m, CAM[1] + 3.0, math.pi]])  # bow to the west, out from under
        cov = renderer.coverage(CAM, camera_rotation(), state, occluder=BRIDGE)[0]
        seen = 0.0 if cov is None else float((cov.body + cov.marker).sum())
        assert seen == pytest.approx(visible_m * HULL.beam_m * PX_PER_M**2, abs=0.6)
    image = renderer.render_radiance(CAM, camera_rotation(), state, occluder=BRIDGE)
    deck_col = int(256 + (2.0 - CAM[0]) * INTR.fx / 26.0)
    np.testing.assert_allclose(image[100, deck_col], BRIDGE.rgb)
    # Nothing is counted twice: hull and deck fractions never add up to more than a whole pixel.
    total = np.zeros((512, 512))
    h, w = occ.fraction.shape
    total[occ.row0 : occ.row0 + h, occ.col0 : occ.col0 + w] += occ.fraction
    h, w = cov.body.shape
    total[cov.row0 : cov.row0 + h, cov.col0 : cov.col0 + w] += cov.body + cov.marker
    assert total[cov.row0 : cov.row0 + h, cov.col0 : cov.col0 + w].max() == 1.0
    assert total.max() <= 1.0 + 1e-12


def test_occluder_validation() -> None:
    with pytest.raises(ValueError, match="convex"):
        Occluder(np.array([[0.0, 0.0], [2.0, 0.0], [1.0, 0.5], [2.0, 2.0], [0.0, 2.0]]), 3.0, (1, 2, 3))
    with pytest.raises(ValueError, match="3 \\(x, y\\) vertices"):
        Occluder(np.array([[0.0, 0.0], [1.0, 0.0]]), 3.0, (1, 2, 3))
    with pytest.raises(ValueError, match="below the camera"):
        HawkEyeRenderer(INTR, [HULL], SEA).occluder_coverage(CAM, camera_rotation(),
                                                             Occluder(BRIDGE.polygon, 31.0, (1, 2, 3)))
    with pytest.raises(ValueError, match="usv_rates"):
        HawkEyeRenderer(INTR, [HULL], SEA).coverage(CAM, camera_rotation(), np.zeros((1, 3)),
                                                    Exposure(0.01, np.zeros((2, 3)), np.zeros(3)))


@pytest.mark.parametrize("seed", range(3))
def test_a_still_hull_is_sampled_only_along_its_outline_with_every_sample_as_before(seed: int) -> None:
    """A pixel whose footprint clears the hull's outline takes all or none of its samples without sampling them: the
    masks must be those of testing every sample of the box, for tilted cameras, altitudes and hull sizes too."""
    rng = np.random.default_rng(seed)
    hulls = [HullAppearance(body_rgb=(220, 40, 40), length_m=float(rng.uniform(0.5, 4.0)),
                            beam_m=float(rng.uniform(0.3, 1.5)), marker_fraction=float(rng.uniform(0.1, 0.5)))
             for _ in range(4)]
    renderer = HawkEyeRenderer(INTR, hulls, SEA, supersample=int(rng.integers(2, 9)))
    n = renderer.sampler.lattice.shape[0]
    skipped = 0
    for k in range(40):
        cam = np.array([0.0, 0.0, rng.uniform(8.0, 60.0)])
        rot = camera_rotation(*rng.uniform(-0.3, 0.3, 2), rng.uniform(-math.pi, math.pi))
        states = np.column_stack((rng.uniform(-20, 20, 4), rng.uniform(-20, 20, 4), rng.uniform(-4, 4, 4)))
        for hull, state in zip(hulls, states):
            box = renderer.sampler.pixel_box(hull, state, cam, rot)
            if box is None:
                continue
            ground = renderer.sampler.box_samples(box, cam, rot)
            dx, dy = ground[:, 0] - state[0], ground[:, 1] - state[1]
            c, s = math.cos(state[2]), math.sin(state[2])
            along, across = c * dx + s * dy, -s * dx + c * dy
            on = (np.abs(across) <= 0.5 * hull.beam_m) & (np.abs(along) <= 0.5 * hull.length_m)
            bow = along >= 0.5 * hull.length_m - hull.marker_fraction * hull.length_m
            shape = (box[1] - box[0], box[3] - box[2], n)
            body, marker = renderer.sampler.sample_masks(hull, state, box, cam, rot)
            np.testing.assert_array_equal(body, (on & ~bow).reshape(shape))
            np.testing.assert_array_equal(marker, (on & bow).reshape(shape))
            skipped += int(np.all(body | marker, axis=2).sum() + np.all(~(body | marker), axis=2).sum())
    assert skipped > 0


from hypothesis import given, settings  # noqa: E402
from hypothesis import strategies as st  # noqa: E402

from hawkeye_sim.renderer import disjoint_boxes  # noqa: E402

_BOX = st.tuples(st.integers(0, 40), st.integers(1, 20), st.integers(0, 40), st.integers(1, 20)).map(
    lambda b: (b[0], b[0] + b[1], b[2], b[2] + b[3]))


@settings(max_examples=300, deadline=None)
@given(st.lists(_BOX, max_size=8))
def test_disjoint_boxes_cover_the_boxes_with_the_bounds_of_their_overlapping_groups(boxes: list) -> None:
    out = disjoint_boxes(boxes)
    grid = np.zeros((len(out), 61, 61), dtype=bool)
    for k, (r0, r1, c0, c1) in enumerate(out):
        grid[k, r0:r1, c0:c1] = True
    assert grid.sum(axis=0).max(initial=0) <= 1  # pairwise disjoint
    for r0, r1, c0, c1 in boxes:
        assert sum(grid[k, r0:r1, c0:c1].all() for k in range(len(out))) == 1  # each box in exactly one
    for r0, r1, c0, c1 in out:  # each the bounding box of the boxes it holds
        inside = [b for b in boxes if r0 <= b[0] and b[1] <= r1 and c0 <= b[2] and b[3] <= c1]
        assert (min(b[0] for b in inside), max(b[1] for b in inside), min(b[2] for b in inside),
                max(b[3] for b in inside)) == (r0, r1, c0, c1)
