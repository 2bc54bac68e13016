"""Per-USV references from the leader state and the USV estimates (pure core of the planner node).

The controller drives a point `lookahead_m` ahead of the hull (Eq. 35 through T of Eq. 7). For that point's
reference this planner uses the slot shifted by l along the slot's direction of motion, r = s + l t_hat, with
feed-forward r_dot = s_dot + l theta_dot_ref n_hat (flatness of the unicycle: theta_ref is the heading of the slot
path, theta_dot_ref = (s_dot x s_ddot) / |s_dot|^2). When the control point tracks r and the heading has settled on
t_hat, the hull centre is on the slot, which is where the formation error is judged. The velocity sent is
r_dot - grad_i J (Eq. 20, 35), the APF attraction taken about r and the repulsion between hull centres.

Far from its slot a USV is speed-limited, and then the fastest way in is a straight line at v_max to the point
where it can first meet its reference (the construction of the physical bound). `intercepts` finds that point on
the UAV's path ahead: the flight plan plus the UAV's present tracking error (its position, velocity, acceleration
and jerk less the plan's; the jerk from the accelerations of two frames) propagated by its tracking law's error
dynamics, exact for the paper's UAV (Eq. 9-11). Chasing the reference's present position instead follows every
wiggle of the UAV's path and arrives seconds later; the present offset from the plan carried forward misses where
the UAV runs ahead of the plan after its start, and the USVs that met their slots then fall behind them.

A hull that cannot move sideways (a dynamic plant in a cross current) holds its path at a crab angle beta to the
slot path; with r = s + l t_hat its centre then sits l sin(beta) to the side of the slot. With
`crab_time_constant_s` > 0 the reference is r = s + l R(beta_bar) t_hat, beta_bar the low-passed difference between
the USV's heading estimate and the slot path's direction, so that the centre comes back onto the slot.

For keeping clear (hawkeye_control.safety), each reference also carries the hull states the camera gave: the USV's
own and those of the others within `neighbour_range_m`, with the USV's share of each pair's avoiding. Of a pair that
comes within that range, the USV with the shorter way to go (in time at v_max to where it meets its reference) gives
way, and sees the other (the stand-on USV, which does not avoid it) going where it means to go. The pair keeps these
roles until the giver has more way to go than the other by `give_way_s`: two USVs that shared the avoiding, or that
swapped roles whenever their ways to go crossed, were seen to sail side by side for tens of seconds, each blocking
the other's way (docs/experiments/keeping-clear.md). USVs out of view are obstacles where they were last seen.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from hawkeye_common.config import param, require, require_nonnegative, require_positive
from hawkeye_common.flight_plan import ErrorAhead, FlightPlanConfig, TrackingLawConfig, error_modes
from hawkeye_common.interfaces import Reference, UavObservation
from hawkeye_common.kinematics import wrap_angle
from hawkeye_common.usv import ControlPointConfig, SafetyConfig, UsvLimits, control_point
from hawkeye_planner.apf import ApfConfig, apf_gradient
from hawkeye_planner.formation import FormationConfig, slot_positions


INTERCEPT_CHUNK = 32  # samples of the flight plan searched first for the USVs' meeting points; each further chunk
                      # is twice the one before


@dataclass(frozen=True)
class PlannerConfig:
    min_path_speed_mps: float = param(0.05, "below this slot speed the path direction t_hat is held", "m/s")
    initial_direction_rad: float = param(0.0, "path direction t_hat assumed before the leader moves", "rad")
    repulsion: str = param("all_visible", "which USVs repel each other: 'all_visible' (every USV the camera "
                           "sees) or 'topology' (only communication neighbours)")
    use_flight_plan: bool = param(True, "aim each approach at the point where the USV can first meet its slot "
                                  "as the UAV's flight plan (flight_plan.*) moves it; false: chase the slots' "
                                  "present positions")
    intercept_horizon_s: float = param(120.0, "how far ahead along the flight plan a meeting point is searched", "s")
    intercept_step_s: float = param(0.05, "time step of that search (the point is interpolated between steps)", "s")
    crab_time_constant_s: float = param(0.0, "time constant of the low-pass filter of each USV's crab angle (its "
                                        "heading estimate less the slot path's direction); 0 = no crab "
                                        "compensation, the point's reference lies along the path", "s")
    crab_max_rad: float = param(0.35, "limit of the filtered crab angle", "rad")
    feedforward_lead_s: float = param(0.0, "the feed-forward velocity is the slot's, predicted this far ahead "
                                      "(v + lead a): it makes up for the lag of a USV's own speed control", "s")

    def __post_init__(self) -> None:
        require_positive(self, "min_path_speed_mps", "intercept_horizon_s", "intercept_step_s", "crab_max_rad")
        require_nonnegative(self, "crab_time_constant_s", "feedforward_lead_s")
        require(self.repulsion in ("all_visible", "topology"), "repulsion",
                f"must be 'all_visible' or 'topology', got {self.repulsion!r}")


@dataclass(frozen=True)
class PlanOutput:
    """(N, 2) arrays in the world frame: control-point reference, its feed-forward velocity (NaN rows for USVs not
    seen: their APF terms are unknown), slots and slot velocity."""

    point: np.ndarray
    velocity: np.ndarray
    slot: np.ndarray
    slot_velocity: np.ndarray


@dataclass(frozen=True)
class Meetings:
    """(N, 2) arrays in the world frame: where each USV's control point can first meet its reference at v_max, and
    the reference's direction of travel there (unit); NaN rows where there is none."""

    point: np.ndarray
    direction: np.ndarray


def lead_in(cp: np.ndarray, meetings: Meetings, turn_radius_m: float) -> np.ndarray:
    """(N, 2) points for the control points `cp` (N, 2) to head for at v_max so that a hull turning on a radius of
    `turn_radius_m` joins its reference's path at the meeting point rather than crossing it: the corner where its
    straight way in meets that path, R tan(turn / 2) before the meeting point, where `turn` is the angle between the
    way in and the reference's direction (at most a quarter turn counts), and at most half the way back."""
    to_meet = meetings.point - cp
    dist = np.hypot(to_meet[:, 0], to_meet[:, 1])
    cos_turn = np.einsum("na,na->n", to_meet, meetings.direction) / np.maximum(dist, 1e-9)
    turn = np.minimum(np.arccos(np.clip(cos_turn, -1.0, 1.0)), 0.5 * np.pi)
    back = np.minimum(turn_radius_m * np.tan(0.5 * turn), 0.5 * dist)
    return meetings.point - back[:, None] * meetings.direction


class FormationPlanner:
    """State: the held path direction (so t_hat is continuous while the leader is at rest), each USV's last seen
    hull position and its filtered crab angle. A USV that is not seen is stopped by its controller (after sailing
    on its dead-reckoned pose for at most `predict_horizon_s`), and the others keep being repelled from where it was
    last seen (`hold`)."""

    def __init__(self, cfg: PlannerConfig, formation: FormationConfig, apf: ApfConfig,
                 plan: FlightPlanConfig = FlightPlanConfig(), limits: UsvLimits = UsvLimits(),
                 point: ControlPointConfig = ControlPointConfig(), safety: SafetyConfig = SafetyConfig(),
                 tracking: TrackingLawConfig = TrackingLawConfig()) -> None:
        self.cfg, self.formation, self.apf, self.flight_plan, self.tracking = cfg, formation, apf, plan, tracking
        self.neighbour_range_m, self.give_way_s = safety.neighbour_range_m, safety.give_way_s
        self.v_max_mps, self.lookahead_m = limits.v_max_mps, point.lookahead_m
        self.turn_radius_m = limits.v_max_mps / limits.w_max_radps
        adj = formation.adjacency_matrix[1:, 1:].astype(bool)
        self._mask = None if cfg.repulsion == "all_visible" else (adj | adj.T)
        self._theta = cfg.initial_direction_rad
        self._last_seen = np.full((formation.n_usv, 2), np.nan)
        self._crab = np.zeros(formation.n_usv)
        self._prev_stamp: int | None = None
        self._prev_acceleration: np.ndarray | None = None  # the UAV's, at the previous frame (for its jerk)
        self._prev_poses = np.full((formation.n_usv, 3), np.nan)  # the estimates of the previous frame
        self._slots = formation.slots
        # The search's times ahead (s) in its chunks, each with the way a USV goes meanwhile at v_max (m) and the
        # tracking error's growth over it.
        tau_all, self._chunks = np.arange(0.0, cfg.intercept_horizon_s, cfg.intercept_step_s), []
        start, size = 0, INTERCEPT_CHUNK
        while start < len(tau_all):
            tau = tau_all[start:start + size]
            self._chunks.append((tau, self.v_max_mps * tau, ErrorAhead(tracking, tau)))
            start, size = start + size, 2 * size
        # _gives[i, j]: USV i gives way to USV j (a pair near each other has exactly one giver; neither when apart).
        self._gives = np.zeros((formation.n_usv, formation.n_usv), dtype=bool)

    def step(self, stamp_ns: int, uav: UavObservation, usv_poses: np.ndarray) -> list[Reference]:
        """Every USV's reference for the frame of `stamp_ns` (ns) from the UAV's own state (its ground projection is
        the leader) and the USV estimates (N, 3) [x, y, yaw], NaN rows for USVs not seen; dt for the crab filter is
        the time since the previous frame (0 at the first)."""
        dt = 0.0 if self._prev_stamp is None else (stamp_ns - self._prev_stamp) * 1e-9
        self._prev_stamp = stamp_ns
        acceleration = uav.acceleration_xy
        jerk = (np.zeros(2) if dt <= 0.0 or self._prev_acceleration is None
                else (acceleration - self._prev_acceleration) / dt)
        self._prev_acceleration = acceleration
        out = self.plan(uav.position[:2], uav.velocity[:2], acceleration, usv_poses, dt)
        own = np.column_stack([uav.position[:2], uav.velocity[:2], acceleration, jerk])
        error = own - self.flight_plan.at(stamp_ns * 1e-9)[:, :4]
        meetings = self.intercepts(stamp_ns * 1e-9, uav.position[:2], usv_poses, error)
        states = self._hull_states(usv_poses, dt)
        seen = np.all(np.isfinite(usv_poses), axis=1)
        cp = control_point(np.where(seen[:, None], usv_poses, 0.0), self.lookahead_m)
        aims = lead_in(cp, meetings, self.turn_radius_m)
        where = np.where(seen[:, None], usv_poses[:, :2], self._last_seen)  # this frame's, else the last seen
        known = np.all(np.isfinite(where), axis=1)
        # Of a pair in each other's way, the USV with the longer way to go (soonest meeting at v_max) stands on and
        # the other, which has time to spare, gives way: the formation's convergence waits for the last.
        met = np.all(np.isfinite(meetings.point), axis=1)[:, None]
        to_go = np.hypot(*(np.where(met, meetings.point, out.point) - cp).T) / self.v_max_mps
        gap = np.where(met, aims, out.point) - cp
        gap_m = np.hypot(*gap.T)
        # A USV not seen in this frame still gets its slot; its feed-forward then lacks the APF terms.
        feed = np.where(np.all(np.isfinite(out.velocity), axis=1)[:, None], out.velocity, out.slot_velocity)
        # The stand-on USV keeps its course and speed: the way it means to go, not the way it goes (it may be held
        # back by the one that gives way), at v_max while on its way.
        intended = np.where((to_go > self.give_way_s)[:, None],
                            gap * (self.v_max_mps / np.maximum(gap_m, 1e-9))[:, None], feed)
        standing = np.column_stack([states[:, :3], intended, np.zeros(len(states))])
        near = known[:, None] & known[None, :] & (
            np.linalg.norm(where[:, None, :] - where[None, :, :], axis=2) < self.neighbour_range_m)
        np.fill_diagonal(near, False)
        self._update_roles(to_go, near & seen[:, None] & seen[None, :])
        refs = []
        for i in range(len(usv_poses)):
            neighbours, obstacles = np.flatnonzero(near[i] & seen), np.flatnonzero(near[i] & ~seen)
            shares = self._gives[i, neighbours].astype(float)
            others = np.where((shares == 1.0)[:, None], standing[neighbours], states[neighbours])
            refs.append(Reference(stamp_ns, out.point[i], feed[i], out.slot[i], out.slot_velocity[i], aims[i],
                                  own=states[i] if seen[i] else None, neighbours=others, shares=shares,
                                  obstacles=where[obstacles], neighbour_ids=tuple(int(j) for j in neighbours),
                                  obstacle_ids=tuple(int(j) for j in obstacles)))
        return refs

    def _update_roles(self, to_go: np.ndarray, pairs: np.ndarray) -> None:
        """Who gives way in each pair of USVs seen near each other (`pairs`, (N, N) symmetric), from their ways to go
        `to_go` (s): a pair that meets takes the USV with less way to go as the giver (the lower index of equals),
        and keeps that role until the giver has more way to go than the other by `give_way_s`, so that the roles
        do not flap while two USVs with about the same way to go pass each other; a pair apart forgets."""
        lead = to_go[None, :] - to_go[:, None]  # lead[i, j] > 0: j has more way to go than i
        index = np.arange(len(to_go))
        first = lead > 0.0
        first |= (lead == 0.0) & (index[:, None] < index[None, :])
        new = pairs & ~(self._gives | self._gives.T)
        flip = pairs & self._gives & (lead < -self.give_way_s)
        gives = np.where(new, first, self._gives)
        gives = np.where(flip, False, gives) | (flip.T & pairs)
        self._gives = gives & pairs

    def _hull_states(self, usv_poses: np.ndarray, dt: float) -> np.ndarray:
        """(N, 6) [x, y, yaw, vx, vy, yaw rate] of each USV: its estimate, and its velocity from this frame's and the
        previous frame's estimates (0 when it was not seen in both)."""
        rate = np.zeros((len(usv_poses), 3))
        both = np.all(np.isfinite(usv_poses), axis=1) & np.all(np.isfinite(self._prev_poses), axis=1)
        if dt > 0.0 and np.any(both):
            change = usv_poses[both] - self._prev_poses[both]
            change[:, 2] = wrap_angle(change[:, 2])
            rate[both] = change / dt
        self._prev_poses = usv_poses.copy()
        return np.column_stack([usv_poses, rate])

    def plan(self, leader_xy: np.ndarray, leader_vel: np.ndarray, leader_acc: np.ndarray,
             usv_poses: np.ndarray, dt: float = 0.0) -> PlanOutput:
        """leader_*: (2,) ground projection of the UAV and its derivatives; usv_poses (N, 3) [x, y, yaw] estimates,
        NaN rows for USVs not seen in this frame; dt (s) since the previous call, for the crab filter."""
        slots = slot_positions(leader_xy, self.formation.slots)  # world-fixed formation: s_dot = leader_vel
        speed2 = float(leader_vel @ leader_vel)
        if speed2 >= self.cfg.min_path_speed_mps ** 2:
            self._theta = float(np.arctan2(leader_vel[1], leader_vel[0]))
            theta_dot = float(leader_vel[0] * leader_acc[1] - leader_vel[1] * leader_acc[0]) / speed2
        else:
            theta_dot = 0.0
        l = self.lookahead_m
        valid = np.all(np.isfinite(usv_poses), axis=1)
        tau = self.cfg.crab_time_constant_s
        if tau > 0.0 and dt > 0.0:
            crab = np.clip(wrap_angle(usv_poses[valid, 2] - self._theta), -self.cfg.crab_max_rad,
                           self.cfg.crab_max_rad)
            self._crab[valid] += min(dt / tau, 1.0) * (crab - self._crab[valid])
        direction = self._theta + self._crab
        t_hat = np.stack([np.cos(direction), np.sin(direction)], axis=1)  # (N, 2)
        n_hat = np.stack([-t_hat[:, 1], t_hat[:, 0]], axis=1)
        point = slots + l * t_hat
        point_vel = leader_vel + self.cfg.feedforward_lead_s * leader_acc + l * theta_dot * n_hat
        hulls = np.where(valid[:, None], usv_poses[:, :2], np.nan)
        yaw = np.where(valid, usv_poses[:, 2], 0.0)
        control_points = control_point(np.column_stack([hulls, yaw]), l)
        self._last_seen[valid] = hulls[valid]
        grad = apf_gradient(control_points, point, hulls, valid, self.apf, self._mask, held=self._last_seen)
        n = len(slots)
        return PlanOutput(point, point_vel - grad, slots, np.tile(leader_vel, (n, 1)))

    def intercepts(self, t: float, leader_xy: np.ndarray, usv_poses: np.ndarray,
                   tracking_error: np.ndarray | None = None) -> Meetings:
        """The earliest points where each USV's control point, at v_max in a straight line, meets its reference
        predicted from the flight plan, and the reference's direction there; NaN rows for unseen USVs, beyond the
        horizon or without a flight plan. The UAV's path ahead is the plan plus its tracking error propagated by its
        tracking law from `tracking_error` (2, 4) (hawkeye_common.flight_plan.tracking_error_ahead), or with none,
        plus its present offset from the plan.

        The plan is searched in growing chunks from now on (INTERCEPT_CHUNK samples, then twice as many each time),
        each only for the USVs not met yet: in formation the meeting point is among the first samples."""
        n = len(usv_poses)
        out, direction = np.full((n, 2), np.nan), np.full((n, 2), np.nan)
        if not self.cfg.use_flight_plan:
            return Meetings(out, direction)
        left = np.flatnonzero(np.all(np.isfinite(usv_poses), axis=1))
        if left.size == 0:
            return Meetings(out, direction)
        cp = control_point(usv_poses[left], self.lookahead_m)  # (M, 2)
        modal = None if tracking_error is None else error_modes(self.tracking, tracking_error)
        offset, last = None, None
        for tau, reach, error_ahead in self._chunks:
            plan, plan_vel = self.flight_plan.track(t + tau)
            if modal is not None:
                error, error_rate = error_ahead(modal)
                plan, plan_vel, offset = plan + error, plan_vel + error_rate, np.zeros(2)
            elif offset is None:
                offset = leader_xy - plan[0]  # the UAV's present tracking offset, carried forward
            ahead = (self.lookahead_m / np.hypot(plan_vel[:, 0], plan_vel[:, 1]))[:, None] * plan_vel  # l t_hat
            target = (plan + offset)[None, :, :] + self._slots[left][:, None, :] + ahead[None, :, :]
            gap = np.linalg.norm(target - cp[:, None, :], axis=2) - reach  # reachable when <= 0
            met = gap <= 0.0
            found = met.any(axis=1)
            k = met.argmax(axis=1)  # the first sample met, where found
            for m in np.flatnonzero(found):
                i, km = left[m], int(k[m])
                direction[i] = plan_vel[km] / np.hypot(*plan_vel[km])
                if km > 0:
                    f = gap[m, km - 1] / (gap[m, km - 1] - gap[m, km])
                    out[i] = target[m, km - 1] + f * (target[m, km] - target[m, km - 1])
                elif last is None:
                    out[i] = target[m, 0]
                else:  # met between the previous chunk's last sample and this one's first
                    g0, p0 = last[0][m], last[1][m]
                    f = g0 / (g0 - gap[m, 0])
                    out[i] = p0 + f * (target[m, 0] - p0)
            still = np.flatnonzero(~found)
            if still.size == 0:
                break
            left, cp = left[still], cp[still]
            last = (gap[still, -1], target[still, -1])
        return Meetings(out, direction)
