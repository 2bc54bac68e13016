"""The simulated world's plant composition."""

from __future__ import annotations

from hawkeye_common.flight_plan import FlightPlanConfig
from hawkeye_sim.uav import UavConfig
from hawkeye_sim.uav_integrator import UavModel
from hawkeye_sim.uav_rigid_body import RigidBodyUav


def make_uav(cfg: UavConfig, plan: FlightPlanConfig) -> UavModel | RigidBodyUav:
    """The UAV plant `cfg.model` names, tracking `plan`: UavModel (Eq. 9) or RigidBodyUav (Eq. 8)."""
    return RigidBodyUav(cfg, plan) if cfg.model == "rigid_body" else UavModel(cfg, plan)
