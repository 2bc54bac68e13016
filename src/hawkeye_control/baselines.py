"""Baseline control laws to compare the fuzzy adaptive terminal SMC with (docs/controller-comparison.md), on the same
control point, limits and saturation handling (fsmc.PointController), and the same planner references.

- `smc`: a plain sliding-mode controller with fixed gains: linear surface S = E + lambda integral(E) and
  u = v_ref - lambda E - K sat(S / phi), with phi = 0 the pure sign. It needs K above the disturbance bound, which the
  fuzzy adaptive law does not (paper Sec. 4).
- `p`: proportional with feed-forward, u = v_ref - k_p E (the feed-forward of the reference velocity plays the part
  of the derivative term).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from hawkeye_common.config import param, require, require_positive
from hawkeye_common.usv import UsvLimits
from hawkeye_control.fsmc import FsmcConfig, FsmcOutput, FuzzySlidingModeController, PointController

LAWS = ("fsmc", "smc", "p")


@dataclass(frozen=True)
class ControlLawConfig:
    law: str = param("fsmc", "control law: fsmc (the paper's fuzzy adaptive terminal SMC), smc (plain SMC with "
                     "fixed gains) or p (proportional with feed-forward)")
    smc_lambda: float = param(1.0, "plain SMC: S = E + lambda integral(E)", "1/s")
    smc_gain_mps: float = param(0.3, "plain SMC: switching gain K, above the disturbance bound", "m/s")
    smc_boundary_m: float = param(0.0, "plain SMC: boundary layer phi of sat(S / phi); 0 is the pure sign", "m")
    p_gain: float = param(2.0, "proportional law: k_p of u = v_ref - k_p E", "1/s")

    def __post_init__(self) -> None:
        require(self.law in LAWS, "law", f"must be one of {LAWS}, got {self.law!r}")
        require_positive(self, "smc_lambda", "smc_gain_mps", "p_gain")
        require(self.smc_boundary_m >= 0.0, "smc_boundary_m", f"must be >= 0, got {self.smc_boundary_m}")


class PlainSmc(PointController):
    """Plain SMC with fixed gains; state: the integral of E (frozen while saturated, as in the FSMC)."""

    def __init__(self, law: ControlLawConfig, limits: UsvLimits, lookahead_m: float) -> None:
        super().__init__(limits, lookahead_m)
        self.law = law
        self.integral = np.zeros(2)

    def step(self, dt: float, pose: np.ndarray, ref_point: np.ndarray, ref_velocity: np.ndarray,
             intercept: np.ndarray | None = None) -> FsmcOutput:
        lam, k, phi = self.law.smc_lambda, self.law.smc_gain_mps, self.law.smc_boundary_m
        E = self.control_point(pose) - ref_point
        S = E + lam * self.integral
        switch = np.sign(S) if phi == 0.0 else np.clip(S / phi, -1.0, 1.0)
        u = ref_velocity - lam * E - k * switch
        v, w, saturated = self.command(u, pose, intercept)
        if not saturated and dt > 0.0:
            self.integral = self.integral + dt * E
        return FsmcOutput(v, w, E, S, np.full(2, k), np.zeros(2), saturated)


class ProportionalLaw(PointController):
    """u = v_ref - k_p E; no state."""

    def __init__(self, law: ControlLawConfig, limits: UsvLimits, lookahead_m: float) -> None:
        super().__init__(limits, lookahead_m)
        self.law = law

    def step(self, dt: float, pose: np.ndarray, ref_point: np.ndarray, ref_velocity: np.ndarray,
             intercept: np.ndarray | None = None) -> FsmcOutput:
        E = self.control_point(pose) - ref_point
        v, w, saturated = self.command(ref_velocity - self.law.p_gain * E, pose, intercept)
        return FsmcOutput(v, w, E, E, np.zeros(2), np.full(2, self.law.p_gain), saturated)


def make_controller(cfg: FsmcConfig, law: ControlLawConfig, limits: UsvLimits,
                    lookahead_m: float) -> FuzzySlidingModeController | PlainSmc | ProportionalLaw:
    """The controller of `law.law`; all three take step(dt, pose, ref_point, ref_velocity, intercept)."""
    if law.law == "smc":
        return PlainSmc(law, limits, lookahead_m)
    if law.law == "p":
        return ProportionalLaw(law, limits, lookahead_m)
    return FuzzySlidingModeController(cfg, limits, lookahead_m)
