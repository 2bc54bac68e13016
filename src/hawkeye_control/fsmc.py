"""Fuzzy adaptive terminal sliding-mode controller of one USV (paper Eq. 26-35; docs/design.md, "Control design").

Per axis of the world frame: sliding surface S = E + integral(lambda1 sgn^(1+1/delta)(E) + lambda2
sgn^(1-1/delta)(E)) (Eq. 26), fuzzy reaching term R (w1 - w3) with triangular memberships over S in [-1, 1]
(Eq. 30-31), adaptive gains R_dot = (w1 - w3) S / alpha and Pi_dot = S^2 / Omega, and the world-velocity command of
Eq. 35 mapped to (v, w) through T^-1 (Eq. 7) within the USV's limits (hawkeye_common.usv). E is the error of the
USV's control point, `lookahead_m` ahead of the hull centre, against the planner's reference for that point.

Sampling: the terminal term's gain grows without bound as E -> 0, so with the 50 ms step it would overshoot and
chatter (mean |dw| 1.7 rad/s per step in the formation); it is limited to `terminal_step_fraction` |E| / dt.

Anti-windup: while the command is saturated the integral and the adaptation are frozen. The adapted gains are kept
in [r_min, r_max] and [pi_min, pi_max] by projection, and do not adapt inside a dead zone |S| < s_deadzone_m, so
measurement noise cannot make them grow without bound.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from hawkeye_common.config import param, require, require_positive
from hawkeye_common.usv import ControlPointConfig, UsvLimits, control_point


def sgn_pow(x: np.ndarray, sigma: float) -> np.ndarray:
    """sgn^sigma(x) = |x|^sigma sign(x), elementwise (Remark 1)."""
    return np.sign(x) * np.abs(x) ** sigma


@dataclass(frozen=True)
class FsmcConfig:
    lambda1: float = param(1.0, "gain of the sgn^(1+1/delta)(E) term of the sliding surface (Eq. 26)", "1/s")
    lambda2: float = param(3.0, "gain of the sgn^(1-1/delta)(E) term (Eq. 26), gives finite-time convergence",
                           "m^(1/delta)/s")
    delta: float = param(3.0, "terminal exponent parameter delta > 1 (Eq. 26)")
    alpha: float = param(10.0, "adaptation constant of R: R_dot = (w1 - w3) S / alpha")
    omega: float = param(50000.0, "adaptation constant of Pi: Pi_dot = S^2 / Omega")
    r0: float = param(2.0, "initial fuzzy output width R (Eq. 31)", "m/s")
    pi0: float = param(1.0, "initial linear reaching gain Pi (Eq. 34)", "1/s")
    r_min: float = param(0.1, "lower bound of the adapted R", "m/s")
    r_max: float = param(5.0, "upper bound of the adapted R", "m/s")
    pi_min: float = param(0.05, "lower bound of the adapted Pi", "1/s")
    pi_max: float = param(5.0, "upper bound of the adapted Pi", "1/s")
    s_deadzone_m: float = param(0.0, "no adaptation while |S| is below this (noise dead zone)", "m")
    terminal_step_fraction: float = param(0.5, "the terminal term lambda2 sgn^(1-1/delta)(E) asks for at most this "
                                          "fraction of |E| per step (|E| / dt); 0 = unlimited", "")

    def __post_init__(self) -> None:
        require_positive(self, "lambda1", "lambda2", "alpha", "omega", "r0", "pi0", "r_max", "pi_max")
        require(self.delta > 1.0, "delta", f"must be > 1, got {self.delta}")
        require(0.0 <= self.r_min <= self.r0 <= self.r_max, "r0", "need 0 <= r_min <= r0 <= r_max")
        require(0.0 <= self.pi_min <= self.pi0 <= self.pi_max, "pi0", "need 0 <= pi_min <= pi0 <= pi_max")
        require(self.s_deadzone_m >= 0.0, "s_deadzone_m", "must be >= 0")
        require(self.terminal_step_fraction >= 0.0, "terminal_step_fraction", "must be >= 0")


@dataclass(frozen=True)
class FsmcOutput:
    """One step's command and internals (for logging and plots; never fed back to the planner)."""

    v: float
    w: float
    E: np.ndarray
    S: np.ndarray
    R: np.ndarray
    Pi: np.ndarray
    saturated: bool


class PointController:
    """What every control law here shares: the control point `lookahead_m` ahead of the hull, and the mapping of its
    world-velocity demand u to (v, w) through T^-1 (Eq. 7) within the USV's limits."""

    def __init__(self, limits: UsvLimits = UsvLimits(),
                 lookahead_m: float = ControlPointConfig().lookahead_m) -> None:
        self.limits, self.lookahead_m = limits, lookahead_m

    def control_point(self, pose: np.ndarray) -> np.ndarray:
        """World position of the point `lookahead_m` ahead of the hull centre."""
        return control_point(pose, self.lookahead_m)

    def velocity_of(self, pose: np.ndarray, v: float, w: float) -> np.ndarray:
        """World velocity (2,) in m/s of the control point under (v m/s, w rad/s): T(theta) [v, w] (Eq. 7)."""
        c, s, l = np.cos(pose[2]), np.sin(pose[2]), self.lookahead_m
        return np.array([c * v - s * l * w, s * v + c * l * w])

    def command(self, u: np.ndarray, pose: np.ndarray, intercept: np.ndarray | None) -> tuple[float, float, bool]:
        """(v, w, saturated) realising the world velocity u (m/s) of the control point as far as the limits allow.

        While u asks for more than v_max the USV heads for `intercept` at v_max (the time-optimal approach) or, with
        none, keeps u's direction: clipping v and w separately would turn the hull away from it."""
        c = self.limits
        saturated = False
        if float(u @ u) > c.v_max_mps ** 2:
            to_go = None if intercept is None else intercept - self.control_point(pose)
            if to_go is not None and float(to_go @ to_go) > 1e-12:
                u = to_go * (c.v_max_mps / np.hypot(*to_go))
            else:
                u = u * (c.v_max_mps / np.hypot(*u))
            saturated = True
        cos_t, sin_t = np.cos(pose[2]), np.sin(pose[2])
        v = cos_t * u[0] + sin_t * u[1]  # T^-1 (Eq. 7) for the point l ahead
        w = (-sin_t * u[0] + cos_t * u[1]) / self.lookahead_m
        v_sat = min(max(v, c.v_min_mps), c.v_max_mps)
        w_sat = min(max(w, -c.w_max_radps), c.w_max_radps)
        return v_sat, w_sat, saturated or v_sat != v or w_sat != w


class FuzzySlidingModeController(PointController):
    """State: the sliding-surface integral and the adapted gains R, Pi (diagonal, per world axis)."""

    def __init__(self, cfg: FsmcConfig, limits: UsvLimits = UsvLimits(),
                 lookahead_m: float = ControlPointConfig().lookahead_m) -> None:
        super().__init__(limits, lookahead_m)
        self.cfg = cfg
        self.reset()

    def reset(self) -> None:
        self.integral = np.zeros(2)
        self.R = np.full(2, self.cfg.r0)
        self.Pi = np.full(2, self.cfg.pi0)

    def step(self, dt: float, pose: np.ndarray, ref_point: np.ndarray, ref_velocity: np.ndarray,
             intercept: np.ndarray | None = None) -> FsmcOutput:
        """Command for pose [x, y, yaw] against the control-point reference and its feed-forward velocity; then,
        unless saturated, advance the integral and the gains by the step length `dt` (s).

        `intercept`: where the control point can meet its moving reference soonest at full speed (from the
        planner). While Eq. 35 demands more than v_max, the USV heads there at v_max: the time-optimal approach,
        where scaling Eq. 35's demand would chase the reference's current position."""
        c = self.cfg
        E = self.control_point(pose) - ref_point
        terminal = c.lambda2 * sgn_pow(E, 1 - 1 / c.delta)
        if dt > 0.0 and c.terminal_step_fraction > 0.0:
            # The term's gain grows without bound as E -> 0; sampled, it would overshoot within a step and chatter.
            terminal = np.sign(E) * np.minimum(np.abs(terminal), c.terminal_step_fraction * np.abs(E) / dt)
        f_E = c.lambda1 * sgn_pow(E, 1 + 1 / c.delta) + terminal
        S = E + self.integral  # Eq. 26
        fuzzy = np.clip(S, -1.0, 1.0)  # w1 - w3 of Eq. 31 for triangular memberships on [-1, 1]
        u = ref_velocity - f_E - self.R * fuzzy - self.Pi * S  # Eq. 35 (ref_velocity = dP_A/dt - grad J)
        v, w, saturated = self.command(u, pose, intercept)
        out = FsmcOutput(v, w, E, S, self.R.copy(), self.Pi.copy(), saturated)
        if not saturated and dt > 0.0:
            self.integral = self.integral + dt * f_E
            adapt = np.abs(S) >= c.s_deadzone_m
            self.R = np.where(adapt, np.clip(self.R + dt * fuzzy * S / c.alpha, c.r_min, c.r_max), self.R)
            self.Pi = np.where(adapt, np.clip(self.Pi + dt * S * S / c.omega, c.pi_min, c.pi_max), self.Pi)
        return out
