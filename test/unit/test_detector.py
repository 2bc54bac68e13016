"""Colour detector on images from the hawk-eye renderer, against the true poses that drew them."""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest

from hawkeye_common.config import ConfigError
from hawkeye_common.camera_model import CameraIntrinsics, camera_rotation
from hawkeye_perception.detector import ColourDetector, Detection, DetectorConfig
from hawkeye_common.appearance import DEFAULT_SEA_RGB, HullAppearance, default_hulls
from hawkeye_sim.renderer import HawkEyeRenderer

INTR = CameraIntrinsics.from_perspective_angle(512, 512, 100.0)
CAM = np.array([3.0, -2.0, 30.0])
HULLS = default_hulls(4)
SEA = DEFAULT_SEA_RGB
HALF_VIEW_M = 256 * 30.0 / INTR.fx  # 35.75 m


def angle_error(a: float, b: float) -> float:
    return abs((a - b + math.pi) % (2.0 * math.pi) - math.pi)


def random_layout(rng: np.random.Generator, half_extent_m: float = 30.0, min_gap_m: float = 4.0) -> np.ndarray:
    """Four hull poses in view, at least min_gap_m apart (touching hulls are tested on their own)."""
    while True:
        states = np.column_stack(
            (
                CAM[0] + rng.uniform(-half_extent_m, half_extent_m, 4),
                CAM[1] + rng.uniform(-half_extent_m, half_extent_m, 4),
                rng.uniform(-math.pi, math.pi, 4),
            )
        )
        gaps = np.linalg.norm(states[:, None, :2] - states[None, :, :2], axis=2) + 1e9 * np.eye(4)
        if gaps.min() >= min_gap_m:
            return states


def detect(states: np.ndarray, R_wc: np.ndarray, detector: ColourDetector | None = None) -> list[Detection | None]:
    detector = detector or ColourDetector(INTR, HULLS, SEA)
    image = HawkEyeRenderer(INTR, HULLS, SEA).render(CAM, R_wc, states)
    return detector.detect(image, CAM, R_wc)


def test_accuracy_random_poses_at_30m() -> None:
    rng = np.random.default_rng(42)
    renderer = HawkEyeRenderer(INTR, HULLS, SEA)
    detector = ColourDetector(INTR, HULLS, SEA)
    pos_err, yaw_err = [], []
    for _ in range(25):
        detector.reset()
        states = random_layout(rng)
        found = detector.detect(renderer.render(CAM, camera_rotation(), states), CAM, camera_rotation())
        for k, (det, state) in enumerate(zip(found, states)):
            assert det is not None and det.index == k
            pos_err.append(math.hypot(det.x - state[0], det.y - state[1]))
            yaw_err.append(angle_error(det.yaw, state[2]))
            # The image centroid is the projection of the hull centre (nadir camera: scale f / 30 about the centre).
            assert det.u == pytest.approx(256.0 + (state[0] - CAM[0]) * INTR.fx / 30.0, abs=0.05)
            assert det.v == pytest.approx(256.0 - (state[1] - CAM[1]) * INTR.fy / 30.0, abs=0.05)
            assert det.area_px == pytest.approx(2.0 * (INTR.fx / 30.0) ** 2, rel=0.01)
    assert max(pos_err) < 0.01
    assert max(yaw_err) < 0.02
    # Measured: position RMS about 0.9 mm (0.006 px), heading RMS about 1 mrad.
    assert math.sqrt(np.mean(np.square(pos_err))) < 0.002
    assert math.sqrt(np.mean(np.square(yaw_err))) < 0.003


def test_tilted_camera_needs_and_uses_its_rotation() -> None:
    rng = np.random.default_rng(4)
    r_true = camera_rotation(roll=0.05, pitch=-0.02, yaw=0.4)
    for _ in range(5):
        states = random_layout(rng, half_extent_m=25.0)
        image = HawkEyeRenderer(INTR, HULLS, SEA).render(CAM, r_true, states)
        found = ColourDetector(INTR, HULLS, SEA).detect(image, CAM, r_true)
        wrong = ColourDetector(INTR, HULLS, SEA).detect(image, CAM, camera_rotation(yaw=0.4))
        for det, bad, state in zip(found, wrong, states):
            assert math.hypot(det.x - state[0], det.y - state[1]) < 0.05
            assert angle_error(det.yaw, state[2]) < 0.02
            # Assuming a stabilised gimbal (yaw only) misplaces the hull by about 30 m * 0.05 rad.
            assert bad is None or math.hypot(bad.x - state[0], bad.y - state[1]) > 1.0


def test_usv_outside_image_is_none() -> None:
    states = np.array(
        [[CAM[0] + HALF_VIEW_M + 3.0, CAM[1], 0.0], [CAM[0], CAM[1] + 5.0, 1.0], [CAM[0] - 60.0, CAM[1], 0.0],
         [CAM[0], CAM[1] - 5.0, -2.0]]
    )
    found = detect(states, camera_rotation())
    assert found[0] is None and found[2] is None
    assert found[1] is not None and found[3] is not None
    assert math.hypot(found[1].x - states[1, 0], found[1].y - states[1, 1]) < 0.01


def test_empty_sea_gives_no_detections() -> None:
    image = np.empty((512, 512, 3), dtype=np.uint8)
    image[:] = SEA
    assert ColourDetector(INTR, HULLS, SEA).detect(image, CAM, camera_rotation()) == [None] * 4


def test_hull_cut_by_the_border() -> None:
    states = np.array(
        [[CAM[0] + HALF_VIEW_M - 0.5, CAM[1], 0.0], [CAM[0], CAM[1] + HALF_VIEW_M - 0.2, 1.2],
         [CAM[0] - 10.0, CAM[1], 0.0], [CAM[0], CAM[1] - 10.0, 0.0]]
    )
    found = detect(states, camera_rotation())
    assert found[0] is None and found[1] is None  # a truncated centroid is biased: not reported by default
    assert found[2] is not None and found[3] is not None
    # Partly seen, it is also under min_area_ratio: both checks off to see what would be reported.
    lenient = ColourDetector(INTR, HULLS, SEA, DetectorConfig(reject_truncated=False, min_area_ratio=0.0))
    cut = detect(states, camera_rotation(), lenient)
    assert cut[0] is not None
    # Only the part inside the image (the back 1.5 m, 0.1 m of bow marker) is measured: its centre is 0.25 m west.
    assert cut[0].x == pytest.approx(states[0, 0] - 0.25, abs=0.05)
    assert np.isfinite([cut[0].x, cut[0].y, cut[0].yaw]).all()


def test_touching_hulls_of_different_colours_are_both_found() -> None:
    """Two hulls seen apart, then side by side touching, their white bow patches run together: each is measured by
    its body alone, the bow from its track, within 4 cm. Seen touching without a track, which white is whose is
    unknown, and a hull whose own patch is lost in the shared white is reported missing, never misplaced."""
    yaw = 0.3
    states = np.array([[CAM[0] + 0.3, CAM[1] + 0.2, yaw], [0.0, 0.0, yaw], [CAM[0] + 15.0, CAM[1], 0.0],
                       [CAM[0] - 15.0, CAM[1], 0.0]])
    side = HULLS[0].beam_m * np.array([-math.sin(yaw), math.cos(yaw)])
    detector = ColourDetector(INTR, HULLS, SEA)
    states[1, :2] = states[0, :2] + 3.0 * side
    assert all(d is not None for d in detect(states, camera_rotation(), detector))
    states[1, :2] = states[0, :2] + side
    for found in (detect(states, camera_rotation(), detector), detect(states, camera_rotation())):
        for det, state in zip(found[:2], states[:2]):
            assert det is None or math.hypot(det.x - state[0], det.y - state[1]) < 0.04
            assert det is None or angle_error(det.yaw, state[2]) < 0.05
    assert all(d is not None for d in detect(states, camera_rotation(), detector)[:2])


def test_track_continuity_ignores_a_far_decoy() -> None:
    # The decoy has USV 0's colour and is larger, so a first detection would take it.
    decoy = dataclasses.replace(HULLS[0], length_m=3.0, beam_m=1.5)
    scene = HawkEyeRenderer(INTR, [HULLS[0], decoy], SEA)
    detector = ColourDetector(INTR, HULLS[:1], SEA)
    r = camera_rotation()
    usv = np.array([CAM[0] - 5.0, CAM[1] + 1.0, 0.2])
    far = np.array([CAM[0] + 20.0, CAM[1] - 15.0, 0.0])
    first = detector.detect(HawkEyeRenderer(INTR, HULLS[:1], SEA).render(CAM, r, usv[None]), CAM, r)[0]
    assert first is not None
    for step in range(1, 4):
        usv = usv + np.array([0.4, 0.1, 0.05])
        det = detector.detect(scene.render(CAM, r, np.array([usv, far])), CAM, r)[0]
        assert det is not None and math.hypot(det.x - usv[0], det.y - usv[1]) < 0.01
    detector.reset()
    det = detector.detect(scene.render(CAM, r, np.array([usv, far])), CAM, r)[0]
    # Without a track the largest blob wins (measured through USV 0's hull model, so only roughly).
    assert math.hypot(det.x - far[0], det.y - far[1]) < 0.5


def test_gate_rejects_jumps_and_track_is_reacquired() -> None:
    cfg = DetectorConfig(max_jump_m=3.0, max_missed_frames=2)
    detector = ColourDetector(INTR, HULLS[:1], SEA, cfg)
    renderer = HawkEyeRenderer(INTR, HULLS[:1], SEA)
    r = camera_rotation()
    near = np.array([[CAM[0], CAM[1], 0.0]])
    jumped = np.array([[CAM[0] + 10.0, CAM[1], 0.0]])
    assert detector.detect(renderer.render(CAM, r, near), CAM, r)[0] is not None
    image = renderer.render(CAM, r, jumped)
    # Missed frames 1 and 2 keep the track; after the third the track is dropped and re-acquired.
    assert [detector.detect(image, CAM, r)[0] for _ in range(3)] == [None, None, None]
    det = detector.detect(image, CAM, r)[0]
    assert det is not None and det.x == pytest.approx(jumped[0, 0], abs=0.01)


def test_sensor_noise_is_tolerated() -> None:
    rng = np.random.default_rng(1)
    states = random_layout(rng)
    image = HawkEyeRenderer(INTR, HULLS, SEA).render(CAM, camera_rotation(), states).astype(float)
    noisy = np.clip(np.rint(image + rng.normal(0.0, 2.0, image.shape)), 0, 255).astype(np.uint8)
    found = ColourDetector(INTR, HULLS, SEA).detect(noisy, CAM, camera_rotation())
    for det, state in zip(found, states):
        assert math.hypot(det.x - state[0], det.y - state[1]) < 0.02
        assert angle_error(det.yaw, state[2]) < 0.02


def test_validation() -> None:
    with pytest.raises(ConfigError, match="max_jump_m"):
        DetectorConfig(max_jump_m=0.0)
    with pytest.raises(ConfigError, match="min_body_fraction"):
        DetectorConfig(min_body_fraction=1.5)
    with pytest.raises(ValueError, match=r"usv_1 \(220, 40, 40\) and usv_2 \(225, 45, 40\) cannot be told apart"):
        ColourDetector(INTR, [HullAppearance((220, 40, 40)), HullAppearance((225, 45, 40))], SEA)
    with pytest.raises(ValueError, match="collinear"):
        # Marker on the sea -> body line: body and marker fractions cannot be told apart.
        ColourDetector(INTR, [HullAppearance((128, 136, 158), marker_rgb=(228, 200, 198))], (28, 72, 118))
    detector = ColourDetector(INTR, HULLS, SEA)
    with pytest.raises(ValueError, match="uint8"):
        detector.detect(np.zeros((256, 256, 3), dtype=np.uint8), CAM, camera_rotation())


def test_gimbal_jitter_is_reproducible_per_frame_and_has_its_spread() -> None:
    from hawkeye_sim.sensor import gimbal_residual

    assert gimbal_residual(1, 50_000_000, 0.0) == (0.0, 0.0)
    assert gimbal_residual(1, 50_000_000, 0.002) == gimbal_residual(1, 50_000_000, 0.002)
    assert gimbal_residual(1, 50_000_000, 0.002) != gimbal_residual(2, 50_000_000, 0.002)
    draws = np.array([gimbal_residual(1, k * 50_000_000, 0.002) for k in range(4000)])
    np.testing.assert_allclose(draws.std(axis=0), 0.002, rtol=0.05)
    np.testing.assert_allclose(draws.mean(axis=0), 0.0, atol=2e-4)


def test_an_unknown_gimbal_residual_misplaces_hulls_by_altitude_times_angle() -> None:
    """Rendered with a 2 mrad residual roll the detector does not know of, each hull moves by about 30 m * 2 mrad
    (more off-centre, where the ray is slanted)."""
    rng = np.random.default_rng(7)
    states = random_layout(rng, half_extent_m=15.0)
    image = HawkEyeRenderer(INTR, HULLS, SEA).render(CAM, camera_rotation(roll=0.002), states)
    found = ColourDetector(INTR, HULLS, SEA).detect(image, CAM, camera_rotation())
    errors = [math.hypot(det.x - s[0], det.y - s[1]) for det, s in zip(found, states)]
    assert all(0.045 < e < 0.08 for e in errors), errors


def test_white_balance_calibrates_out_the_light_and_survives_sensor_noise() -> None:
    """A warm, dim light ([0.85, 0.75, 0.6] per channel) and 2 rgb8 units of noise: the frame's median gives the
    light back, so the hulls are found within 3 mm; without the calibration half of them are lost in every frame and
    the others misplaced by up to 4 cm."""
    from hawkeye_sim.sensor import expose

    rng = np.random.default_rng(11)
    balanced = ColourDetector(INTR, HULLS, SEA)
    fixed = ColourDetector(INTR, HULLS, SEA, DetectorConfig(white_balance=False))
    uncalibrated: list[float] = []
    for k in range(3):
        states = random_layout(rng, half_extent_m=25.0)
        clean = HawkEyeRenderer(INTR, HULLS, SEA).render(CAM, camera_rotation(), states)
        assert expose(clean, [1.0, 1.0, 1.0], 0.0, 1, k) is clean  # the identity costs nothing
        image = expose(clean, [0.85, 0.75, 0.6], 2.0, 1, k)
        balanced.reset(), fixed.reset()  # a new random layout each frame: no track to gate against
        for det, state in zip(balanced.detect(image, CAM, camera_rotation()), states):
            assert det is not None and math.hypot(det.x - state[0], det.y - state[1]) < 0.005
            assert angle_error(det.yaw, state[2]) < 0.05
        found = fixed.detect(image, CAM, camera_rotation())
        uncalibrated += [math.hypot(det.x - state[0], det.y - state[1]) for det, state in zip(found, states) if det]
        assert None in found  # a hull lost
    assert max(uncalibrated) > 0.02  # and others misplaced by centimetres
    # Under the configured light, calibrating changes nothing at all.
    states = random_layout(rng, half_extent_m=25.0)
    clean = HawkEyeRenderer(INTR, HULLS, SEA).render(CAM, camera_rotation(), states)
    fixed.reset()
    assert ColourDetector(INTR, HULLS, SEA).detect(clean, CAM, camera_rotation()) == fixed.detect(
        clean, CAM, camera_rotation())


@pytest.mark.parametrize("seed", range(4))
def test_seeds_from_the_pixels_off_the_sea_match_the_whole_image_search(seed: int,
                                                                       monkeypatch: pytest.MonkeyPatch) -> None:
    """Few pixels off the sea: seeds come from the exact test on those alone; many: a projection of the whole image
    thins them first. Both must give the same seeds and detections, also for colours at the edge of a hull's
    seeds."""
    import hawkeye_perception.segmentation as segmentation

    rng = np.random.default_rng(seed)
    states = random_layout(rng)
    image = HawkEyeRenderer(INTR, HULLS, SEA).render(CAM, camera_rotation(), states)
    image = np.clip(image + rng.normal(0.0, 3.0, image.shape), 0, 255).astype(np.uint8)
    # 2x2 speckles on the sea (a seed component's smallest area is 4 px): random colours, and mixes of sea and a
    # body either side of min_body_fraction.
    n = 300
    rows, cols = rng.integers(0, 511, n), rng.integers(0, 511, n)
    colours = rng.integers(0, 256, (n, 3)).astype(float)
    body = np.array([h.body_rgb for h in HULLS], dtype=float)[rng.integers(0, len(HULLS), n // 2)]
    t = DetectorConfig().min_body_fraction + rng.uniform(-0.01, 0.01, (n // 2, 1))
    colours[n // 2:] = np.asarray(SEA) + t * (body - np.asarray(SEA))
    for dr in (0, 1):
        for dc in (0, 1):
            image[rows + dr, cols + dc] = np.rint(colours).astype(np.uint8)
    seeds, found = {}, {}
    for share in (0.0, 1.0):
        monkeypatch.setattr(segmentation, "_SPARSE_SHARE", share)
        detector = ColourDetector(INTR, HULLS, SEA)
        calls: list[list[tuple[np.ndarray, np.ndarray]]] = []
        finder = detector._seed_finder
        original = finder.find
        finder.find = lambda image: (calls.append(original(image)), calls[-1])[1]  # type: ignore[method-assign]
        found[share] = detector.detect(image, CAM, camera_rotation())
        seeds[share] = calls[0]
    as_sets = {share: [set(zip(r.tolist(), c.tolist())) for r, c in seeds[share]] for share in seeds}
    assert as_sets[0.0] == as_sets[1.0]
    speckles = set(zip(rows[n // 2:].tolist(), cols[n // 2:].tolist()))
    assert len(speckles & set().union(*as_sets[1.0])) >= 10  # the speckles at the seeds' edge are in the test
    assert found[0.0] == found[1.0]
    assert sum(d is not None for d in found[1.0]) >= 3


def test_channel_medians_are_numpys() -> None:
    from hawkeye_perception.colours import channel_medians

    rng = np.random.default_rng(1)
    for n in (1, 2, 7, 16384):
        pixels = rng.integers(0, 256, (n, 3)).astype(np.uint8)
        np.testing.assert_array_equal(channel_medians(pixels), np.median(pixels, axis=0))
