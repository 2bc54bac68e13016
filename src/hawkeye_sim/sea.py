"""Random sea and current: a seeded, reproducible disturbance of the USVs (pure; no clock, no ROS).

The sea is a sum of `components` regular deep-water waves whose amplitudes follow a JONSWAP (or, with gamma = 1,
Pierson-Moskowitz) spectrum of significant height `hs_m` and peak period `tp_s` (DNV-RP-C205 (2010) Sec. 3.5.5,
with its normalising factor 1 - 0.287 ln gamma), random phases, frequencies jittered inside equal bins (so the sea
does not repeat after 2 pi / d_omega) and directions spread uniformly around `direction_rad`.

For the kinematic plant the disturbance is a velocity: the waves' surface orbital velocity at the hull, rescaled so
that its amplitude is `velocity_amplitude_mps` (the amplitude of the equivalent regular wave, whose orbital speed
is constant: RMS |d| = amplitude / sqrt(2)), plus a current that turns slowly around its mean.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike

from hawkeye_common.config import param, require, require_finite, require_nonnegative, require_positive
from hawkeye_common.constants import G_MPS2

RHO_KGPM3 = 1025.0  # sea water
SPECTRA = ("none", "jonswap", "pierson_moskowitz")
# Frequencies of the discretised spectrum, as multiples of the peak frequency: below 0.5 and above 3 the JONSWAP
# spectrum (gamma 3.3) holds 1 % of its energy.
OMEGA_RANGE = (0.5, 3.0)


@dataclass(frozen=True)
class SeaConfig:
    spectrum: str = param("none", "wave spectrum: none (calm, the paper scenario), jonswap or pierson_moskowitz")
    hs_m: float = param(0.5, "significant wave height H_s", "m")
    tp_s: float = param(3.0, "peak period T_p", "s")
    gamma: float = param(3.3, "JONSWAP peak enhancement factor (1 gives Pierson-Moskowitz)")
    direction_rad: float = param(0.0, "mean direction the waves travel to, from +x counter-clockwise", "rad")
    spread_rad: float = param(0.5, "half-width of the uniform spread of wave directions around the mean", "rad")
    components: int = param(32, "number of regular waves summed")
    seed: int = param(1, "seed of the phases, frequencies and directions")
    velocity_amplitude_mps: float = param(0.1, "amplitude of the velocity disturbance of the kinematic plant "
                                          "(RMS |d| = amplitude / sqrt(2))", "m/s")
    drift_coefficient: float = param(0.1, "second-order drift force as a fraction of that on a wall that reflects "
                                     "every wave (dynamic plant only; a 2 m hull in 14 m waves lets most pass)")
    current_mps: tuple[float, ...] = param([0.0, 0.0], "mean current [x, y]", "m/s")
    current_variation_mps: float = param(0.0, "magnitude of the slowly turning part of the current", "m/s")
    current_period_s: float = param(120.0, "period in which the varying part of the current turns once", "s")

    def __post_init__(self) -> None:
        require(self.spectrum in SPECTRA, "spectrum", f"must be one of {SPECTRA}, got {self.spectrum!r}")
        require_positive(self, "hs_m", "tp_s", "current_period_s")
        require(self.gamma >= 1.0, "gamma", f"must be >= 1, got {self.gamma}")
        require(self.components >= 1, "components", f"must be >= 1, got {self.components}")
        require(len(self.current_mps) == 2 and all(map(math.isfinite, self.current_mps)), "current_mps",
                f"needs two finite numbers [x, y], got {list(self.current_mps)}")
        require(0.0 <= self.drift_coefficient <= 1.0, "drift_coefficient",
                f"must be within [0, 1], got {self.drift_coefficient}")
        require_nonnegative(self, "spread_rad", "velocity_amplitude_mps", "current_variation_mps")
        require_finite(self, "hs_m", "tp_s", "gamma", "direction_rad", "spread_rad", "velocity_amplitude_mps",
                       "current_variation_mps", "current_period_s")


def jonswap(omega: ArrayLike, hs_m: float, tp_s: float, gamma: float) -> np.ndarray:
    """One-sided JONSWAP spectral density S(omega) in m^2 s/rad (DNV-RP-C205 Eq. 3.5.5); gamma = 1 gives the
    Pierson-Moskowitz spectrum. Its zeroth moment is H_s^2 / 16 to within about 1 % for 1 <= gamma <= 7."""
    w = np.asarray(omega, dtype=float)
    wp = 2.0 * math.pi / tp_s
    sigma = np.where(w <= wp, 0.07, 0.09)
    pm = 5.0 / 16.0 * hs_m ** 2 * wp ** 4 * w ** -5.0 * np.exp(-1.25 * (w / wp) ** -4.0)
    return (1.0 - 0.287 * math.log(gamma)) * pm * gamma ** np.exp(-0.5 * ((w - wp) / (sigma * wp)) ** 2)


class RandomSea:
    """The sea and current of one scenario; every quantity is a function of time t (s) and position xy (m)."""

    def __init__(self, cfg: SeaConfig) -> None:
        self.cfg = cfg
        rng = np.random.default_rng(cfg.seed)
        n = cfg.components
        wp = 2.0 * math.pi / cfg.tp_s
        lo, hi = OMEGA_RANGE[0] * wp, OMEGA_RANGE[1] * wp
        d_omega = (hi - lo) / n
        self.omega = lo + (np.arange(n) + rng.uniform(0.0, 1.0, n)) * d_omega  # rad/s
        gamma = 1.0 if cfg.spectrum == "pierson_moskowitz" else cfg.gamma
        self.amplitude = np.sqrt(2.0 * jonswap(self.omega, cfg.hs_m, cfg.tp_s, gamma) * d_omega)  # m
        self.direction = cfg.direction_rad + cfg.spread_rad * rng.uniform(-1.0, 1.0, n)
        self.wavenumber = self.omega ** 2 / G_MPS2  # deep water, rad/m
        self._unit = np.column_stack([np.cos(self.direction), np.sin(self.direction)])  # (K, 2) directions of travel
        self._k_vec = self.wavenumber[:, None] * self._unit  # (K, 2) wave vectors, rad/m
        self.phase = rng.uniform(0.0, 2.0 * math.pi, n)
        self._current_phase = float(rng.uniform(0.0, 2.0 * math.pi))
        self.calm = cfg.spectrum == "none"
        # Orbital speed amplitude of each component at the surface is a_k omega_k; the sum's "equivalent regular
        # wave" amplitude is the root of their sum of squares.
        self._velocity_scale = cfg.velocity_amplitude_mps / float(np.sqrt(np.sum((self.amplitude * self.omega) ** 2)))

    def _phases(self, t: float, xy: np.ndarray) -> np.ndarray:
        """(N, K) phase of every component at every position."""
        return np.asarray(xy, dtype=float).reshape(-1, 2) @ self._k_vec.T - self.omega * t + self.phase

    def elevation(self, t: float, xy: ArrayLike) -> np.ndarray:
        """Surface elevation (N,) in m at positions xy (N, 2); zero for a calm sea."""
        xy = np.asarray(xy, dtype=float).reshape(-1, 2)
        if self.calm:
            return np.zeros(len(xy))
        return np.cos(self._phases(t, xy)) @ self.amplitude

    def slope(self, t: float, xy: ArrayLike) -> np.ndarray:
        """Surface slope (N, 2) = (d eta / dx, d eta / dy) at positions xy (N, 2); zero for a calm sea."""
        xy = np.asarray(xy, dtype=float).reshape(-1, 2)
        if self.calm:
            return np.zeros((len(xy), 2))
        return -np.sin(self._phases(t, xy)) @ (self.amplitude[:, None] * self._k_vec)

    def slope_grid(self, t: float, x: ArrayLike, y: ArrayLike) -> np.ndarray:
        """Surface slope (len(y), len(x), 2), float32, on the regular grid x (Nx,) by y (Ny,) in m, row j = y[j].

        Each component's exp(i k.p) factors into exp(i k_x x) exp(i k_y y), so the whole grid is one complex
        (Ny, K) @ (K, 2 Nx) product instead of Nx Ny K sines: what makes a textured sea affordable per frame.
        """
        x, y = np.asarray(x, dtype=float), np.asarray(y, dtype=float)
        if self.calm:
            return np.zeros((len(y), len(x), 2), dtype=np.float32)
        # eta = Re sum_k c_k exp(i k.p) with c_k = a_k exp(i (phase_k - omega_k t)); grad eta = Re sum_k i k c_k ...
        c = self.amplitude * np.exp(1j * (self.phase - self.omega * t))
        e_x = np.exp(1j * np.outer(self._k_vec[:, 0], x))  # (K, Nx)
        e_y = np.exp(1j * np.outer(y, self._k_vec[:, 1]))  # (Ny, K)
        ikc = 1j * self._k_vec * c[:, None]  # (K, 2)
        rhs = np.concatenate((ikc[:, 0, None] * e_x, ikc[:, 1, None] * e_x), axis=1).astype(np.complex64)
        # Single precision: slopes to ~1e-7, and OpenBLAS runs this product over 10x faster than in double.
        grid = (e_y.astype(np.complex64) @ rhs).real  # (Ny, 2 Nx) float32
        return np.stack((grid[:, : len(x)], grid[:, len(x):]), axis=-1)

    def mean_square_slope(self) -> np.ndarray:
        """Mean squares (2,) of d eta / dx and d eta / dy over space and time: sum_k a_k^2 k_{x,y}^2 / 2."""
        if self.calm:
            return np.zeros(2)
        return 0.5 * (self.amplitude[:, None] ** 2 * self._k_vec ** 2).sum(axis=0)

    def orbital_velocity(self, t: float, xy: ArrayLike) -> np.ndarray:
        """Horizontal surface orbital velocity (N, 2) in m/s at positions xy (N, 2) (deep water, z = 0)."""
        xy = np.asarray(xy, dtype=float).reshape(-1, 2)
        if self.calm:
            return np.zeros((len(xy), 2))
        speed = np.cos(self._phases(t, xy)) * (self.amplitude * self.omega)  # (N, K)
        return speed @ self._unit

    def orbital_acceleration(self, t: float, xy: ArrayLike, velocity_xy: ArrayLike | None = None) -> np.ndarray:
        """Rate of change (N, 2) in m/s^2 of the horizontal surface orbital velocity at positions xy (N, 2): at those
        fixed points (the water's own acceleration), or as seen from points moving at velocity_xy (N, 2) m/s, whose
        every component then changes at its encounter frequency omega - k.velocity. The advective term of the
        water's own acceleration, second order in the wave height, is left out."""
        xy = np.asarray(xy, dtype=float).reshape(-1, 2)
        if self.calm:
            return np.zeros((len(xy), 2))
        rate = np.broadcast_to(self.omega, (len(xy), len(self.omega)))
        if velocity_xy is not None:
            rate = rate - np.asarray(velocity_xy, dtype=float).reshape(-1, 2) @ self._k_vec.T  # (N, K)
        return (np.sin(self._phases(t, xy)) * (self.amplitude * self.omega) * rate) @ self._unit

    def current(self, t: float) -> np.ndarray:
        """Current (2,) in m/s: the mean plus a part of fixed magnitude that turns once per current_period_s."""
        c = self.cfg
        angle = 2.0 * math.pi * t / c.current_period_s + self._current_phase
        return np.asarray(c.current_mps, dtype=float) + c.current_variation_mps * np.array([math.cos(angle),
                                                                                            math.sin(angle)])

    def envelope_squared(self, t: float, xy: ArrayLike) -> np.ndarray:
        """Squared wave envelope (N,) in m^2, |sum_k a_k exp(i psi_k)|^2: only the difference-frequency terms of the
        squared elevation, so it varies slowly; its mean is sum a_k^2 (= 2 m0), constant for one regular wave."""
        xy = np.asarray(xy, dtype=float).reshape(-1, 2)
        if self.calm:
            return np.zeros(len(xy))
        return np.abs(np.exp(1j * self._phases(t, xy)) @ self.amplitude) ** 2

    def drift_force(self, t: float, xy: ArrayLike, yaw: ArrayLike, length_m: float, beam_m: float) -> np.ndarray:
        """Mean and slowly varying second-order wave drift force (N, 2) in N, world frame, on hulls at xy (N, 2)
        heading yaw (N,): 0.5 rho g C_drift B_eff A(t)^2 along the mean wave direction (Newman's approximation with
        the wall-sided, deep-water drift of Faltinsen (1990) Sec. 5.2), B_eff the hull's width across the waves."""
        relative = np.asarray(yaw, dtype=float) - self.cfg.direction_rad
        width = length_m * np.abs(np.sin(relative)) + beam_m * np.abs(np.cos(relative))
        magnitude = 0.5 * RHO_KGPM3 * G_MPS2 * self.cfg.drift_coefficient * width * self.envelope_squared(t, xy)
        return magnitude[:, None] * np.array([math.cos(self.cfg.direction_rad), math.sin(self.cfg.direction_rad)])

    def water_velocity(self, t: float, xy: ArrayLike) -> np.ndarray:
        """The water's horizontal velocity (N, 2) in m/s at positions xy (N, 2): orbital velocity of the waves of
        height hs_m, not rescaled, plus the current; what a dynamic hull model moves relative to."""
        return self.orbital_velocity(t, xy) + self.current(t)

    def velocity_disturbance(self, t: float, xy: ArrayLike) -> np.ndarray:
        """Velocity (N, 2) in m/s added to the kinematic plant at positions xy (N, 2): the rescaled orbital velocity
        plus the current."""
        xy = np.asarray(xy, dtype=float).reshape(-1, 2)
        waves = np.zeros((len(xy), 2)) if self.calm else self._velocity_scale * self.orbital_velocity(t, xy)
        return waves + self.current(t)
