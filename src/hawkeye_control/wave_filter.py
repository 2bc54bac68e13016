"""Wave filter of one USV's position estimate (pure; no clock, no ROS): a Kalman filter that splits the camera's
position into its low-frequency part, which the formation controller should act on, and the first-order wave motion,
which a thrust-limited hull can neither cancel across its heading nor should chase (Fossen 2021, Handbook of Marine
Craft Hydrodynamics and Motion Control, 2nd ed., Sec. 11.3; Balchen et al. 1976).

Per world axis the state is x = [xi, xi_dot, p, b]:
    xi_ddot = -omega0^2 xi - 2 zeta omega0 xi_dot + w_xi     (wave motion: an oscillator at the peak as met)
    p_dot   = u_h + b                                        (low-frequency position)
    b_dot   = w_b                                            (slowly varying drift: current, wave drift, slip)
    y       = p + xi + v                                     (the camera's measurement)
u_h is the USV's own command as the hull follows it: through a first-order lag of `command_lag_s`. Because p
follows the command, its estimate lags the true low-frequency motion far less than a notch or low-pass filter would;
a notch at the wave peak destabilised the loop (docs/experiments/harsh.md). The process noise is
discretised to first order (Q dt).

Along its heading the hull has thrust, and the surge autopilot's bandwidth is near the waves': `surge_compensation`
takes that fraction of the wave velocity xi_dot along the heading, predicted `compensation_lead_s` ahead by the wave
model, off the speed command (PosePredictor.compensated_speed). The lag in u_h is what lets the filter tell the
hull's answer to this command from the waves: without it the compensation feeds on itself.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from hawkeye_common.config import param, require, require_finite, require_nonnegative


@dataclass(frozen=True)
class WaveFilterConfig:
    peak_period_s: float = param(0.0, "peak period of the wave motion the filter removes (omega0 = 2 pi / period): "
                                 "the sea's T_p as the moving hull meets it (its encounter period); "
                                 "0 = no wave filter", "s")
    damping: float = param(0.1, "relative damping zeta of the wave model, 0 < zeta < 1 (its bandwidth)")
    wave_noise: float = param(1.0, "spectral density of the wave model's driving noise w_xi", "m/s^1.5")
    bias_noise: float = param(0.5, "spectral density of the drift's random walk w_b", "m/s^1.5")
    position_noise: float = param(0.01, "spectral density of the unmodelled low-frequency motion", "m/s^0.5")
    measurement_noise_m: float = param(0.01, "standard deviation of the camera's position error", "m")
    command_lag_s: float = param(0.0, "time constant of the hull's speed behind its command, which drives the "
                                 "low-frequency position (0 = at once)", "s")
    surge_compensation: float = param(0.0, "fraction of the predicted wave velocity along the heading taken off "
                                      "the speed command (0 = none, 1 = all)")
    compensation_lead_s: float = param(0.5, "how far ahead the wave velocity is predicted for the compensation: "
                                       "about the hull's lag", "s")

    def __post_init__(self) -> None:
        require_finite(self, "peak_period_s", "damping", "wave_noise", "bias_noise", "position_noise",
                       "measurement_noise_m", "command_lag_s", "surge_compensation", "compensation_lead_s")
        require(0.0 < self.damping < 1.0, "damping", f"must be in (0, 1), got {self.damping}")
        require_nonnegative(self, "peak_period_s", "wave_noise", "bias_noise", "position_noise", "command_lag_s",
                            "compensation_lead_s")
        require(0.0 <= self.surge_compensation <= 1.0, "surge_compensation",
                f"must be in [0, 1], got {self.surge_compensation}")
        require(self.measurement_noise_m > 0.0, "measurement_noise_m", f"must be > 0, got {self.measurement_noise_m}")

    @property
    def enabled(self) -> bool:
        return self.peak_period_s > 0.0


def transition(omega0: float, zeta: float, dt: float) -> np.ndarray:
    """exp(A dt) (4, 4) of the model above, in closed form (underdamped oscillator; p, b a double integrator)."""
    wd = omega0 * math.sqrt(1.0 - zeta * zeta)
    decay = math.exp(-zeta * omega0 * dt)
    c, s = math.cos(wd * dt), math.sin(wd * dt)
    k = zeta * omega0 / wd
    return np.array([[decay * (c + k * s), decay * s / wd, 0.0, 0.0],
                     [-decay * omega0 * omega0 * s / wd, decay * (c - k * s), 0.0, 0.0],
                     [0.0, 0.0, 1.0, dt],
                     [0.0, 0.0, 0.0, 1.0]])


class WaveFilter:
    """Both world axes of one USV; state (2, 4) and covariance (2, 4, 4). Starts on its first measurement."""

    _H = np.array([1.0, 0.0, 1.0, 0.0])

    def __init__(self, cfg: WaveFilterConfig) -> None:
        if not cfg.enabled:
            raise ValueError("WaveFilter needs peak_period_s > 0")
        self.cfg = cfg
        self.omega0 = 2.0 * math.pi / cfg.peak_period_s
        self.x: np.ndarray | None = None
        self.P = np.zeros((2, 4, 4))
        self._u_hull = np.zeros(2)  # u_h: the command as the hull follows it, m/s

    def _predict(self, dt: float, u_xy: np.ndarray) -> None:
        c = self.cfg
        F = transition(self.omega0, c.damping, dt)
        Q = np.diag([0.0, c.wave_noise ** 2, c.position_noise ** 2, c.bias_noise ** 2]) * dt
        # The command drives p through the lag, integrated exactly over the step; its effect on the other states
        # within one step is second order.
        gap = u_xy - self._u_hull
        settled = 1.0 - math.exp(-dt / c.command_lag_s) if c.command_lag_s > 0.0 else 1.0
        moved = u_xy * dt - gap * c.command_lag_s * settled
        self._u_hull = self._u_hull + settled * gap
        self.x = self.x @ F.T
        self.x[:, 2] += moved
        self.P = F @ self.P @ F.T + Q

    def update(self, xy: np.ndarray | None, dt: float, u_xy: np.ndarray) -> np.ndarray | None:
        """Low-frequency position (2,) in m after the step of dt (s) under the commanded world velocity u_xy (2,) m/s
        of that step, corrected by the measurement xy (2,) m, or predicted only when xy is None (not seen)."""
        if self.x is None:
            if xy is None:
                return None
            self.x = np.column_stack([np.zeros(2), np.zeros(2), np.asarray(xy, dtype=float), np.zeros(2)])
            self._u_hull = np.asarray(u_xy, dtype=float).copy()
            r2 = self.cfg.measurement_noise_m ** 2
            self.P = np.tile(np.diag([r2, (self.omega0 ** 2) * r2, r2, 0.0]), (2, 1, 1))
            return self.x[:, 2].copy()
        if dt > 0.0:
            self._predict(dt, np.asarray(u_xy, dtype=float))
        if xy is not None:
            H = self._H
            innovation = np.asarray(xy, dtype=float) - self.x @ H
            PH = self.P @ H  # (2, 4)
            S = PH @ H + self.cfg.measurement_noise_m ** 2  # (2,)
            K = PH / S[:, None]
            self.x = self.x + K * innovation[:, None]
            self.P = self.P - K[:, :, None] * PH[:, None, :]
        return self.x[:, 2].copy()

    @property
    def wave_motion(self) -> np.ndarray | None:
        """The estimated first-order wave displacement xi (2,) in m."""
        return None if self.x is None else self.x[:, 0].copy()

    def wave_velocity(self, lead_s: float = 0.0) -> np.ndarray | None:
        """The wave velocity xi_dot (2,) in m/s the wave model predicts lead_s (s) ahead."""
        if self.x is None:
            return None
        F = transition(self.omega0, self.cfg.damping, lead_s)[:2, :2]
        return self.x[:, :2] @ F[1]
