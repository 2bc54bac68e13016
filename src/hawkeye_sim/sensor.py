"""What the camera adds to a rendered frame besides the scene, drawn from a seed and the frame's stamp so that
a re-rendered frame is identical in every run: the gimbal's residual roll and pitch (`gimbal_residual`) and the
sensor's exposure (`expose`: the light's gain, Gaussian noise, rounding and saturation to rgb8).
"""

from __future__ import annotations

from collections.abc import Sequence
from concurrent.futures import Future, ThreadPoolExecutor

import cv2
import numpy as np


def gimbal_residual(seed: int, stamp_ns: int, std_rad: float) -> tuple[float, float]:
    """The gimbal's residual (roll, pitch) in rad of the frame at stamp_ns: Gaussian, the same for a re-rendered
    frame and in every run (drawn from the seed and the stamp, not from a running generator)."""
    if std_rad == 0.0:
        return 0.0, 0.0
    roll, pitch = np.random.default_rng([seed, stamp_ns]).normal(0.0, std_rad, 2)
    return float(roll), float(pitch)


def radiance_noise(shape: tuple[int, int, int], noise_std_dn: float, seed: int, stamp_ns: int) -> np.ndarray:
    """The Gaussian noise (shape) float32 that `expose` adds to a float frame at stamp_ns."""
    noise = np.empty((shape[0], shape[1] * shape[2]), dtype=np.float32)
    # OpenCV's generator, seeded from (seed, stamp), draws Gaussian noise three times as fast as numpy's. It is
    # per thread, so the numbers are the same in any thread.
    cv2.setRNGSeed(int(np.random.SeedSequence([seed, stamp_ns]).generate_state(1)[0] & 0x7FFFFFFF))
    cv2.randn(noise, 0.0, float(noise_std_dn))
    return noise.reshape(shape)


class NoiseAhead:
    """radiance_noise of each frame. When a frame's noise is asked for, a worker thread draws that of the frame
    expected next (this stamp plus the last interval between stamps), beside the work on this one: in harsh.yaml the
    draw took a tenth of a frame's work. A frame at any other stamp has its noise drawn when asked for; a repeated
    or earlier one leaves the draw ahead in place."""

    def __init__(self, shape: tuple[int, int, int], noise_std_dn: float, seed: int) -> None:
        self.shape, self.noise_std_dn, self.seed = shape, noise_std_dn, seed
        self._pool = ThreadPoolExecutor(max_workers=1, thread_name_prefix="sensor_noise")
        self._ahead: tuple[int, Future[np.ndarray]] | None = None
        self._last: int | None = None

    def __call__(self, stamp_ns: int) -> np.ndarray:
        if self._ahead is not None and self._ahead[0] == stamp_ns:
            noise = self._ahead[1].result()
            self._ahead = None
        else:
            noise = radiance_noise(self.shape, self.noise_std_dn, self.seed, stamp_ns)
        if self._last is not None and stamp_ns > self._last:
            expected = 2 * stamp_ns - self._last
            self._ahead = (expected, self._pool.submit(radiance_noise, self.shape, self.noise_std_dn, self.seed,
                                                       expected))
        self._last = stamp_ns
        return noise


def expose(rgb: np.ndarray, gain_rgb: Sequence[float], noise_std_dn: float, seed: int, stamp_ns: int,
           noise: np.ndarray | None = None) -> np.ndarray:
    """What the sensor records of a rendered frame: each channel scaled by the light's gain (level and colour
    temperature), plus Gaussian noise of noise_std_dn (rgb8 units) drawn from the seed and the frame's stamp,
    rounded and clipped to uint8. The identity for a uint8 frame, unit gains and no noise. A float frame
    (render_radiance) may exceed 255 before the gain: the sensor saturates after it. Its noise, radiance_noise,
    may be given already drawn."""
    gain = np.asarray(gain_rgb, dtype=float)
    if gain.shape != (3,) or np.any(gain < 0.0):
        raise ValueError(f"gain_rgb must be 3 values >= 0, got {gain_rgb!r}")
    if np.all(gain == 1.0) and noise_std_dn == 0.0:
        if rgb.dtype == np.uint8:
            return rgb
        return np.clip(np.rint(rgb), 0, 255).astype(np.uint8)
    if rgb.dtype != np.uint8:
        # A render_radiance frame (texture, glint, blur, occluder): single precision throughout, a third of the cost.
        out = np.empty(rgb.shape, dtype=np.float32)
        gain32 = gain.astype(np.float32)
        for c in range(3):  # by channel: broadcast over 3 channels, numpy loops once per pixel
            np.multiply(rgb[..., c], gain32[c], out=out[..., c], dtype=np.float32)
        if noise_std_dn > 0.0:
            out += radiance_noise(rgb.shape, noise_std_dn, seed, stamp_ns) if noise is None else noise
        np.clip(out, 0.0, 255.0, out=out)
        return np.rint(out, out=out).astype(np.uint8)
    out = rgb * gain
    if noise_std_dn > 0.0:
        out = out + np.random.default_rng([seed, stamp_ns]).normal(0.0, noise_std_dn, rgb.shape)
    return np.clip(np.rint(out), 0, 255).astype(np.uint8)
