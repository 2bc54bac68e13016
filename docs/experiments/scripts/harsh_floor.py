"""How far the waves of a scenario's sea move hulls that hold their path exactly, by frequency band.

Each of the scenario's hulls starts on its slot and holds the slot path's heading and speed perfectly (the path of
the UAV's flight plan; the hull's own autopilot, no position feedback) for the scenario's duration, once in the
scenario's sea and once in its current alone; the difference is what the waves do. Printed per sea seed, over the
last 20 s (the window of `steady_state_max_error_m`), the largest and the RMS x/y component of two parts of it:
"waves", what a 4 s moving average removes (the waves as met, periods of 2-5 s), which the formation loop cannot
act on, with its largest parts along and across the path (the hull has thrust along it only); and "slow", the 4 s
average less the 20 s one (wave groups and their drift force), which the loop can partly take away
(docs/experiments/harsh.md, "What limits the error: the waves' own motion").

Then the same hulls under an ideal wave canceller, a bound on what any law acting through this hull's thrust and
turn could take away: it knows the true orbital velocity of the water ahead of each hull, which no sensor here
gives, and turns the hull so that its speed cancels the part across the path (yaw rate within the scenario's limit)
and takes the part along the path off its speed.

    .venv/bin/python docs/experiments/scripts/harsh_floor.py [--config config/harsh.yaml] [--seeds 1 2 3 4] [--hs 0.2]
"""

from __future__ import annotations

import argparse
from dataclasses import replace
from pathlib import Path

import numpy as np

from hawkeye_common.config import from_params
from hawkeye_common.flight_plan import FlightPlanConfig
from hawkeye_common.kinematics import wrap_angle
from hawkeye_common.scenario import node_parameters
from hawkeye_common.usv import UsvLimits, saturate
from hawkeye_planner.formation import FormationConfig
from hawkeye_sim.fossen import FossenUsvConfig, FossenUsvs
from hawkeye_sim.sea import RandomSea, SeaConfig

ROOT = Path(__file__).resolve().parents[3]
STEP_S = 0.05
WINDOW_S = 20.0
WAVE_S = 4.0  # what a moving average over this removes: the waves as met (periods of 2-5 s)
SLOW_S = 20.0  # between the averages over WAVE_S and this: wave groups and their drift force (periods of 4-20 s)
HEADING_GAIN = 2.0  # 1/s of the ideal heading hold
# The ideal canceller: the best of a small search on sea seeds 1-4 (docs/experiments/harsh.md, "What limits the
# error: the waves' own motion").
CANCEL_HEADING_GAIN = 5.0  # 1/s
CANCEL_YAW_LEAD_S = 0.5  # the orbital velocity this far ahead sets the heading offset: the yaw response's lag
CANCEL_SURGE_LEAD_S = 0.7  # and this far ahead the speed's: the surge autopilot's lag
CANCEL_SURGE_GAIN = 1.3  # more than 1: the lagging surge response meets the waves attenuated


def passive_track(sea: RandomSea, fossen: FossenUsvConfig, plan: FlightPlanConfig, slots: np.ndarray, duration_s: float,
                  cancel: UsvLimits | None = None) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(t (K+1,), hull positions (K+1, N, 2), yaw-rate commands (K, N) in rad/s) of hulls that start on their slots
    and hold the slot path's heading and speed, in `sea`; with `cancel` (the commands' limits), under the ideal wave
    canceller (module docstring)."""
    k_end = int(round(duration_s / STEP_S))
    t = np.arange(k_end + 1) * STEP_S
    _, vel = plan.track(t)
    heading = np.unwrap(np.arctan2(vel[:, 1], vel[:, 0]))
    speed = np.hypot(vel[:, 0], vel[:, 1])
    heading_rate = np.gradient(heading, STEP_S)
    n = len(slots)
    boats = FossenUsvs(fossen, n)
    boats.nu[:, 0] = speed[0]
    pose = np.column_stack([slots, np.full(n, heading[0])])
    xy = np.empty((k_end + 1, n, 2))
    xy[0] = pose[:, :2]
    yaw_rate = np.empty((k_end, n))
    offset = np.zeros(n)  # the canceller's heading offset, rad
    for k in range(k_end):
        v, w = np.full(n, speed[k]), heading_rate[k] + HEADING_GAIN * wrap_angle(heading[k] - pose[:, 2])
        if cancel is not None:
            along = np.array([np.cos(heading[k]), np.sin(heading[k])])

            def water(lead_s: float) -> np.ndarray:
                return sea.orbital_velocity(k * STEP_S + lead_s, pose[:, :2] + lead_s * speed[k] * along)

            across = water(CANCEL_YAW_LEAD_S) @ np.array([-along[1], along[0]])
            previous, offset = offset, -np.arcsin(np.clip(across / speed[k], -0.9, 0.9))
            w = (heading_rate[k] + (offset - previous) / STEP_S
                 + CANCEL_HEADING_GAIN * wrap_angle(heading[k] + offset - pose[:, 2]))
            v, w = saturate(v - CANCEL_SURGE_GAIN * water(CANCEL_SURGE_LEAD_S) @ along, w, cancel)
        pose = boats.step_in_sea(sea, k * STEP_S, pose, v, w, STEP_S)
        xy[k + 1], yaw_rate[k] = pose[:, :2], w
    return t, xy, yaw_rate


def moving_average(x: np.ndarray, span_s: float) -> np.ndarray:
    """Centred moving average over span_s along axis 0 of x (K, ...)."""
    n = int(round(span_s / STEP_S))
    kernel = np.ones(n) / n
    return np.apply_along_axis(lambda s: np.convolve(s, kernel, mode="same"), 0, x)


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--config", type=Path, default=ROOT / "config" / "harsh.yaml")
    parser.add_argument("--seeds", type=int, nargs="+", default=[1, 2, 3, 4, 5, 6, 7, 8])
    parser.add_argument("--hs", type=float, default=None, help="significant wave height in m (default: the config's)")
    args = parser.parse_args(argv)
    sim = node_parameters(args.config, "/sim")
    if sim.get("usv_dynamics") != "fossen":
        print(f"{args.config}: usv_dynamics is not fossen; this benchmark is for the Fossen plant")
        return 1
    sea_cfg = from_params(SeaConfig, sim, "sea.")
    if args.hs is not None:
        sea_cfg = replace(sea_cfg, hs_m=args.hs)
    fossen, plan = from_params(FossenUsvConfig, sim, "fossen."), from_params(FlightPlanConfig, sim, "flight_plan.")
    slots = from_params(FormationConfig, sim, "formation.").slots
    duration = float(sim["duration_s"])
    print(f"{args.config.name}: H_s {sea_cfg.hs_m} m, T_p {sea_cfg.tp_s} s; how far the waves move hulls that hold "
          f"the path's heading and speed, x/y components over {duration - WINDOW_S:.0f}-{duration:.0f} s; waves: "
          f"less the {WAVE_S:.0f} s average, slow: that less the {SLOW_S:.0f} s average")
    # Run on for half the longer average, so that both are whole over the judged window.
    # The reference: the same hulls in the same current without the waves.
    t, calm, _ = passive_track(RandomSea(replace(sea_cfg, spectrum="none")), fossen, plan, slots,
                               duration + SLOW_S / 2)
    window = (t >= duration - WINDOW_S - 1e-9) & (t <= duration + 1e-9)
    _, vel = plan.track(t[window])
    along_path = (vel / np.hypot(vel[:, 0], vel[:, 1])[:, None])[:, None, :]  # (K, 1, 2)
    limits = from_params(UsvLimits, sim)
    peaks = {False: [], True: []}
    for seed in args.seeds:
        sea = RandomSea(replace(sea_cfg, seed=seed))
        for cancel in (False, True):
            # What the waves move the hulls by: the path and the current cancel.
            _, xy, yaw_rate = passive_track(sea, fossen, plan, slots, duration + SLOW_S / 2,
                                            limits if cancel else None)
            moved = xy - calm
            wave = (moved - moving_average(moved, WAVE_S))[window]
            slow = (moving_average(moved, WAVE_S) - moving_average(moved, SLOW_S))[window]
            peaks[cancel].append(float(np.abs(wave).max()))
            along = np.sum(wave * along_path, axis=-1)
            across = wave[..., 1] * along_path[..., 0] - wave[..., 0] * along_path[..., 1]
            print(f"  sea seed {seed}{', ideal canceller' if cancel else ''}: waves max {peaks[cancel][-1]:.3f} m, "
                  f"RMS {float(np.sqrt(np.mean(wave ** 2))):.3f} m (max {float(np.abs(along).max()):.3f} m along "
                  f"the path, {float(np.abs(across).max()):.3f} m across); slow max {float(np.abs(slow).max()):.3f} "
                  f"m, RMS {float(np.sqrt(np.mean(slow ** 2))):.3f} m")
            if cancel:
                # What the canceller leaves of the turn rate for a formation loop, which needs it too.
                w = yaw_rate[window[:-1]]
                at_limit = float(np.mean(np.abs(w) >= limits.w_max_radps - 1e-9))
                print(f"    its yaw rate: RMS {float(np.sqrt(np.mean(w ** 2))):.3f} rad/s, at the limit "
                      f"{limits.w_max_radps} rad/s {100.0 * at_limit:.0f} % of the time")
    for cancel, name in ((False, "waves"), (True, "waves under the ideal canceller")):
        print(f"  {name} over {len(args.seeds)} seeds: max {min(peaks[cancel]):.3f} to {max(peaks[cancel]):.3f} m, "
              f"mean {np.mean(peaks[cancel]):.3f} m")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
