"""Camera realism end to end: the camera pipeline (hawkeye_sim.camera_sim) renders the formation's view
with one effect at a time, and the colour detector finds every hull within a stated tolerance or reports it
missing, never a glint or a biased partial blob."""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest

from hawkeye_common.config import ConfigError
from hawkeye_common.appearance import DEFAULT_SEA_RGB, default_hulls
from hawkeye_perception.detector import ColourDetector, DetectorConfig
from hawkeye_common.scene import CameraConfig
from hawkeye_sim.camera_sim import CameraSimulator, RenderConfig
from hawkeye_sim.renderer import HawkEyeRenderer
from hawkeye_sim.sea import RandomSea, SeaConfig

CAMERA = CameraConfig()
HULLS = default_hulls(4)
SEA = RandomSea(SeaConfig(spectrum="jonswap", hs_m=0.5, tp_s=3.0, direction_rad=0.5, seed=1))
SLOTS = np.array([[-5.0, -5.0], [-10.0, 10.0], [-10.0, -10.0], [-5.0, 5.0]])
LEVEL = CAMERA.rotation((0.0, 0.0, 0.0))
# The sun 66 deg up in the west: its mirror point 13 m west of nadir, the glitter right over the formation.
SUN = dict(sun_azimuth_rad=math.pi, sun_elevation_rad=1.15)
WAVY = dict(wave_texture_contrast=1.0, **SUN)
GLINT = dict(WAVY, glint_peak_dn=1000.0)
ROBUST = DetectorConfig(local_sea=True, reject_glint=True, min_area_ratio=0.9)


def scene(t: float) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """UAV on (t, sin t) at 30 m and the hulls near their slots moving with it: position, velocity, states, rates."""
    uav = np.array([t, math.sin(t), 30.0])
    vel = np.array([1.0, math.cos(t), 0.0])
    yaw = math.atan2(vel[1], vel[0])
    wobble = 0.3 * np.sin(0.7 * t + np.arange(4))[:, None]
    states = np.column_stack((uav[:2] + SLOTS + wobble, np.full(4, yaw)))
    rates = np.column_stack((np.tile(vel[:2], (4, 1)), np.full(4, -math.sin(t) / (1.0 + math.cos(t) ** 2))))
    return uav, vel, states, rates


def run(render: dict, detector: DetectorConfig | None, times) -> list[list[float | None]]:
    """Position error (m) of every hull in every frame, None where the detector reports it missing."""
    sim = CameraSimulator(RenderConfig(**render), CAMERA, HULLS, DEFAULT_SEA_RGB, SEA)
    det = ColourDetector(CAMERA.intrinsics, HULLS, DEFAULT_SEA_RGB, detector)
    out = []
    for t in times:
        uav, vel, states, rates = scene(t)
        image = sim.frame(int(round(t * 1e9)), uav, (0.0, 0.0, 0.0), states, vel, rates)
        out.append([None if d is None else math.hypot(d.x - s[0], d.y - s[1])
                    for d, s in zip(det.detect(image, uav, LEVEL), states)])
    return out


def errors(results: list[list[float | None]]) -> np.ndarray:
    return np.array([e for frame in results for e in frame if e is not None])


def missing(results: list[list[float | None]]) -> int:
    return sum(e is None for frame in results for e in frame)


@pytest.mark.parametrize("key, value", [("exposure_s", -0.01), ("wave_texture_contrast", 1.5),
                                        ("sun_elevation_rad", 0.0), ("glint_peak_dn", -1.0),
                                        ("glint_roughness", 0.0), ("surface_grid_m", 0.0), ("surface_step_px", 0),
                                        ("occluder_polygon_m", [0.0, 0.0, 1.0, 0.0, 1.0]),
                                        ("occluder_polygon_m", [0.0, 0.0, 2.0, 0.0, 1.0, 0.5, 2.0, 2.0, 0.0, 2.0]),
                                        ("occluder_height_m", -1.0), ("occluder_rgb", [0, 0, 300])])
def test_bad_render_config_names_the_key(key: str, value) -> None:
    with pytest.raises(ConfigError, match=key):
        RenderConfig(**{key: tuple(value) if isinstance(value, list) else value})


def test_bad_detector_config_names_the_key() -> None:
    with pytest.raises(ConfigError, match="min_area_ratio"):
        DetectorConfig(min_area_ratio=1.0)


def test_defaults_render_exactly_the_paper_image() -> None:
    uav, vel, states, rates = scene(23.0)
    sim = CameraSimulator(RenderConfig(), CAMERA, HULLS, DEFAULT_SEA_RGB, SEA)
    expected = HawkEyeRenderer(CAMERA.intrinsics, HULLS, DEFAULT_SEA_RGB).render(uav, LEVEL, states)
    np.testing.assert_array_equal(sim.frame(23_000_000_000, uav, (0.0, 0.0, 0.0), states, vel, rates), expected)


def test_hulls_on_a_wave_textured_sea() -> None:
    """Waves of Hs 0.5 m, Tp 3 s shaded by a 66 deg sun, 2 units of noise: with the local sea colour every hull is
    found within 1 cm in every frame (4 mm measured); against the configured flat colour the default detector's
    moments of the body's core (min_area_ratio > 0) do as well, and without them some are off by 4 cm."""
    times = np.arange(20.0, 30.0, 0.5)
    render = dict(WAVY, noise_std_dn=2.0)
    local = run(render, DetectorConfig(local_sea=True), times)
    assert missing(local) == 0 and errors(local).max() < 0.01
    flat = run(render, None, times)
    assert missing(flat) == 0 and errors(flat).max() < 0.01
    whole = run(render, DetectorConfig(min_area_ratio=0.0), times)
    assert errors(whole).max() > 0.03


def test_glints_never_become_hulls_nor_bias_them() -> None:
    """The glitter zone of a 66 deg sun over the formation (glints of 1000 units, saturated white like the bow
    markers): with glint rejection each hull is within 3 cm or reported missing (a glint touching it before its
    track has a heading); without, glints taken for bow markers misplace hulls by over 30 cm."""
    times = np.arange(20.0, 30.0, 0.5)
    robust = run(GLINT, ROBUST, times)
    assert errors(robust).max() < 0.03
    assert missing(robust) <= 8  # of 80
    naive = run(GLINT, DetectorConfig(local_sea=True), times)
    assert errors(naive).max() > 0.3
    # A frame full of glints and no hull in view: nothing is reported.
    uav, vel, states, rates = scene(24.0)
    away = states.copy()
    away[:, 0] += 200.0
    sim = CameraSimulator(RenderConfig(**GLINT), CAMERA, HULLS, DEFAULT_SEA_RGB, SEA)
    image = sim.frame(24_000_000_000, uav, (0.0, 0.0, 0.0), away, vel, rates)
    assert np.count_nonzero(np.all(image == 255, axis=2)) > 500
    assert ColourDetector(CAMERA.intrinsics, HULLS, DEFAULT_SEA_RGB, ROBUST).detect(image, uav, LEVEL) == [None] * 4


def test_motion_blur_is_measured_at_mid_exposure() -> None:
    """A 20 ms exposure centred on the stamp, hulls at 1.5 m/s and turning at 0.5 rad/s, the UAV at 1.4 m/s: the
    detector finds each hull at its position at the stamp within 3 mm, 1.5 cm from where it was when the exposure
    began."""
    uav, vel = np.array([2.0, 1.0, 30.0]), np.array([1.0, 1.0, 0.0])
    states = np.column_stack((uav[:2] + SLOTS, np.array([0.3, -1.2, 2.5, 0.9])))
    rates = np.column_stack((1.5 * np.cos(states[:, 2]), 1.5 * np.sin(states[:, 2]), np.full(4, 0.5)))
    sim = CameraSimulator(RenderConfig(exposure_s=0.02), CAMERA, HULLS, DEFAULT_SEA_RGB, SEA)
    image = sim.frame(5_000_000_000, uav, (0.0, 0.0, 0.0), states, vel, rates)
    still = HawkEyeRenderer(CAMERA.intrinsics, HULLS, DEFAULT_SEA_RGB).render(uav, LEVEL, states)
    assert np.count_nonzero(np.any(image != still, axis=2)) > 100  # blurred
    found = ColourDetector(CAMERA.intrinsics, HULLS, DEFAULT_SEA_RGB).detect(image, uav, LEVEL)
    for det, state, rate in zip(found, states, rates):
        assert math.hypot(det.x - state[0], det.y - state[1]) < 0.003
        start = state[:2] - 0.01 * rate[:2]
        assert math.hypot(det.x - start[0], det.y - start[1]) > 0.012


def test_a_partly_hidden_hull_is_reported_missing_not_biased() -> None:
    """A hull sliding under a footbridge deck (4 m above the water) in 5 cm steps: with min_area_ratio 0.9 (the
    default) it is within 6 cm or missing, and missing once 15 % of it is hidden; without the check, the centroid of
    the part still seen is reported, up to 40 cm off. (The grey deck unmixes to about 0.3 of the red body, so the
    pixel row next to the hull pulls the centroid by up to 5 cm: measured 4 cm with the stern at the deck's edge.)"""
    deck = dict(occluder_polygon_m=(1.0, -40.0, 3.0, -40.0, 3.0, 40.0, 1.0, 40.0), occluder_height_m=4.0)
    cam = np.array([3.0, -2.0, 30.0])
    edge = cam[0] + (1.0 - cam[0]) * 30.0 / 26.0  # where the deck starts to hide the water, seen from the camera
    sim = CameraSimulator(RenderConfig(**deck), CAMERA, HULLS[:1], DEFAULT_SEA_RGB, SEA)
    checked = ColourDetector(CAMERA.intrinsics, HULLS[:1], DEFAULT_SEA_RGB)
    unchecked = ColourDetector(CAMERA.intrinsics, HULLS[:1], DEFAULT_SEA_RGB, DetectorConfig(min_area_ratio=0.0))
    worst_unchecked = 0.0
    for hidden_m in np.arange(0.0, 1.6, 0.05):
        state = np.array([[edge - 1.0 + hidden_m, cam[1] + 3.0, math.pi]])  # stern first under the deck
        image = sim.frame(0, cam, (0.0, 0.0, 0.0), state)
        det = checked.detect(image, cam, LEVEL)[0]
        if det is not None:
            assert math.hypot(det.x - state[0, 0], det.y - state[0, 1]) < 0.06
        if hidden_m >= 0.3:
            assert det is None
        if hidden_m <= 0.1:
            assert det is not None
        det = unchecked.detect(image, cam, LEVEL)[0]
        if det is not None:
            worst_unchecked = max(worst_unchecked, math.hypot(det.x - state[0, 0], det.y - state[0, 1]))
    assert worst_unchecked > 0.3


def test_a_hull_leaving_the_view_is_reported_missing_not_cut() -> None:
    """Sailing east out of the image: found within 2 mm while whole, missing from when it touches the border."""
    cam = np.array([0.0, 0.0, 30.0])
    half_view = 256 * 30.0 / CAMERA.intrinsics.fx
    sim = CameraSimulator(RenderConfig(), CAMERA, HULLS[:1], DEFAULT_SEA_RGB, SEA)
    det = ColourDetector(CAMERA.intrinsics, HULLS[:1], DEFAULT_SEA_RGB)
    for x in np.arange(half_view - 2.5, half_view + 1.5, 0.1):
        state = np.array([[x, 3.0, 0.0]])
        found = det.detect(sim.frame(0, cam, (0.0, 0.0, 0.0), state), cam, LEVEL)[0]
        if x + 1.0 < half_view - 0.2:
            assert found is not None and abs(found.x - x) < 0.002
        elif x + 1.0 > half_view:
            assert found is None


def test_white_balance_holds_under_a_warm_dim_light_with_waves_and_glint() -> None:
    """The frame's median is still the sea's under texture and sparse glints, so the per-frame white balance
    calibrates a warm, dim light ([0.8, 0.7, 0.55], slowly varying by 10 %) as it does on a flat sea: hulls
    within 3 cm or missing. Without it hulls are lost and misplaced."""
    times = np.arange(20.0, 30.0, 0.5)
    light = dict(GLINT, light_gain_rgb=(0.8, 0.7, 0.55), light_variation=0.1, light_period_s=8.0, noise_std_dn=2.0)
    balanced = run(light, ROBUST, times)
    assert errors(balanced).max() < 0.03 and missing(balanced) <= 8
    unbalanced = run(light, dataclasses.replace(ROBUST, white_balance=False), times)
    assert missing(unbalanced) > 40 or errors(unbalanced).max() > 0.1


def test_the_noise_drawn_ahead_is_the_noise_of_its_frame_whatever_the_order_of_frames(
        monkeypatch: pytest.MonkeyPatch) -> None:
    """A frame one interval after the two before it gets its noise from the worker, drawn while the previous frame
    was made; a skipped, repeated or earlier frame has its own drawn when asked for, and a repeated one (a re-sent
    step) keeps the draw ahead. Either way it is radiance_noise of its stamp."""
    import threading

    from hawkeye_sim import sensor

    shape, step = (6, 5, 3), 50_000_000
    asked: list[int] = []  # stamps drawn in this thread
    draw = sensor.radiance_noise

    def recorded(shape: tuple[int, int, int], std: float, seed: int, stamp_ns: int) -> np.ndarray:
        if threading.current_thread() is threading.main_thread():
            asked.append(stamp_ns // step)
        return draw(shape, std, seed, stamp_ns)

    monkeypatch.setattr(sensor, "radiance_noise", recorded)
    ahead = sensor.NoiseAhead(shape, 2.0, 7)
    for k in [0, 1, 2, 3, 5, 5, 4, 6, 8, 8, 10]:
        assert np.array_equal(ahead(k * step), draw(shape, 2.0, 7, k * step))
    assert asked == [0, 1, 5, 5, 4, 6, 8]
    assert not np.array_equal(draw(shape, 2.0, 7, 0), draw(shape, 2.0, 7, step))
