"""Camera render and detector cost per frame, and the detector's accuracy, for each of the camera's effects.

Renders the paper scenario's view (UAV on (t, sin t) at 30 m, the four hulls in their slots, moving with it) for
each camera configuration below, through the camera node's own pipeline (hawkeye_sim.camera_sim) and detector,
one process, one BLAS thread (as the launcher runs the nodes), and prints ms per frame for rendering and for
detection, plus the detector's position error (RMS, max) and the frames a hull was reported missing.

    .venv/bin/python benchmarks/camera_render.py [--frames 40] [--only paper harsh]

Checked by test/bench/test_camera_accuracy.py (`python3 scripts/test.py -m bench`).
"""

from __future__ import annotations

import os

os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")  # before numpy loads OpenBLAS, as hawkeye_common.dds does

import argparse  # noqa: E402
import math  # noqa: E402
import time  # noqa: E402

import numpy as np  # noqa: E402

from hawkeye_common.appearance import DEFAULT_SEA_RGB, default_hulls  # noqa: E402
from hawkeye_perception.detector import ColourDetector, DetectorConfig  # noqa: E402
from hawkeye_common.scene import CameraConfig  # noqa: E402
from hawkeye_sim.camera_sim import CameraSimulator, RenderConfig  # noqa: E402
from hawkeye_sim.sea import RandomSea, SeaConfig  # noqa: E402

SLOTS = np.array([[-5.0, -5.0], [-10.0, 10.0], [-10.0, -10.0], [-5.0, 5.0]])
SEA = SeaConfig(spectrum="jonswap", hs_m=0.5, tp_s=3.0, gamma=3.3, direction_rad=0.5, spread_rad=0.5, seed=1)
# A 2 m wide footbridge across the formation's path at x = 30..32 m, 4 m above the water.
BRIDGE = [30.0, -30.0, 32.0, -30.0, 32.0, 30.0, 30.0, 30.0]
HARSH = dict(wave_texture_contrast=1.0, sun_azimuth_rad=math.pi, sun_elevation_rad=1.15, glint_peak_dn=1000.0,
             glint_roughness=0.05, noise_std_dn=2.0, light_gain_rgb=(0.8, 0.7, 0.55), light_variation=0.1,
             exposure_s=0.01, occluder_polygon_m=BRIDGE, occluder_height_m=4.0)
CONFIGS = {
    "paper": {},
    "noise 2 DN": dict(noise_std_dn=2.0),
    "texture": dict(wave_texture_contrast=1.0, sun_azimuth_rad=math.pi, sun_elevation_rad=1.15),
    "texture+glint": dict(wave_texture_contrast=1.0, sun_azimuth_rad=math.pi, sun_elevation_rad=1.15,
                          glint_peak_dn=1000.0),
    "blur 10 ms": dict(exposure_s=0.01),
    "occluder": dict(occluder_polygon_m=BRIDGE, occluder_height_m=4.0),
    "harsh": HARSH,
}
HARSH_DETECTOR = DetectorConfig(local_sea=True, reject_glint=True, min_area_ratio=0.9)


def scene(t: float) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """UAV position and velocity, hull states [x, y, yaw] and rates [vx, vy, yaw rate] at time t (s)."""
    uav = np.array([t, math.sin(t), 30.0])
    vel = np.array([1.0, math.cos(t), 0.0])
    yaw = math.atan2(vel[1], vel[0])
    yaw_rate = -math.sin(t) / (1.0 + math.cos(t) ** 2)
    wobble = 0.3 * np.sin(0.7 * t + np.arange(4))[:, None]  # not exactly in the slots
    states = np.column_stack((uav[:2] + SLOTS + wobble, np.full(4, yaw)))
    rates = np.column_stack((np.tile(vel[:2], (4, 1)), np.full(4, yaw_rate)))
    return uav, vel, states, rates


def measure(name: str, frames: int) -> dict[str, float | int]:
    """Configuration `name` of CONFIGS over `frames` frames from t = 20 s, 0.5 s apart: ms a frame to render and to
    detect, the detector's position error (RMS and max, m, over the hulls it reported) and the sightings missing."""
    cfg = RenderConfig(**CONFIGS[name])
    camera = CameraConfig()
    sim = CameraSimulator(cfg, camera, default_hulls(4), DEFAULT_SEA_RGB, RandomSea(SEA))
    detector = ColourDetector(camera.intrinsics, default_hulls(4), DEFAULT_SEA_RGB,
                              None if name in ("paper", "noise 2 DN", "blur 10 ms") else HARSH_DETECTOR)
    render_s = detect_s = 0.0
    errors: list[float] = []
    missing = 0
    for k in range(frames):
        t = 20.0 + 0.5 * k  # 20..40 s: the formation passes under the bridge at about t = 36..42 s
        uav, vel, states, rates = scene(t)
        stamp_ns = int(round(t * 1e9))
        start = time.perf_counter()
        image = sim.frame(stamp_ns, uav, (0.0, 0.0, 0.0), states, vel, rates)
        render_s += time.perf_counter() - start
        start = time.perf_counter()
        found = detector.detect(image, uav, camera.rotation((0.0, 0.0, 0.0)))
        detect_s += time.perf_counter() - start
        for det, state in zip(found, states):
            if det is None:
                missing += 1
            else:
                errors.append(math.hypot(det.x - state[0], det.y - state[1]))
    err = np.asarray(errors) if errors else np.array([math.nan])
    return {"render_ms": 1e3 * render_s / frames, "detect_ms": 1e3 * detect_s / frames,
            "error_rms_m": float(math.sqrt(np.mean(err ** 2))), "error_max_m": float(err.max()), "missing": missing,
            "sightings": 4 * frames}


def main(argv: list[str] | None = None) -> None:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--frames", type=int, default=40)
    p.add_argument("--only", nargs="*", choices=list(CONFIGS), default=list(CONFIGS))
    args = p.parse_args(argv)
    print(f"512x512, supersample 8, {args.frames} frames per configuration, t = 20 .. {20 + 0.5 * args.frames} s")
    for name in args.only:
        r = measure(name, args.frames)
        print(f"{name:14s} render {r['render_ms']:6.1f} ms/frame   detect {r['detect_ms']:6.1f} ms/frame   error RMS "
              f"{1e3 * r['error_rms_m']:6.1f} mm, max {1e3 * r['error_max_m']:6.1f} mm   missing "
              f"{r['missing']}/{r['sightings']}", flush=True)


if __name__ == "__main__":
    main()
