"""The wave-frequency motion a hull rides in a scenario's sea when it holds its path exactly.

Each of the scenario's hulls starts on its slot and holds the slot path's heading and speed perfectly (the path of
the UAV's flight plan; the hull's own autopilot, no position feedback), in the scenario's sea and current, for the
scenario's duration. Printed per sea seed: the largest and the RMS x/y component of what a 4 s moving average of
the position removes, over the last 20 s, the window of `steady_state_max_error_m`. The formation loop acts below
about 1 rad/s, through a hull without sway thrust that turns at most 0.3 rad/s, so it can take little of this away
(docs/design-notes.md, "Harsh scenario").

    .venv/bin/python benchmarks/harsh_floor.py [--config config/harsh.yaml] [--seeds 1 2 3 4]
"""

from __future__ import annotations

import argparse
from dataclasses import replace
from pathlib import Path

import numpy as np
import yaml

from hawkeye_common.config import from_params
from hawkeye_planner.formation import FormationConfig
from hawkeye_sim.fossen import FossenUsvConfig, FossenUsvs
from hawkeye_sim.sea import RandomSea, SeaConfig
from hawkeye_sim.uav import UavConfig, reference_track
from hawkeye_sim.usv import wrap_angle

ROOT = Path(__file__).resolve().parents[1]
STEP_S = 0.05
WINDOW_S = 20.0
AVERAGE_S = 4.0
HEADING_GAIN = 2.0  # 1/s of the ideal heading hold


def passive_excursion(sea: RandomSea, fossen: FossenUsvConfig, uav: UavConfig, slots: np.ndarray,
                      duration_s: float) -> np.ndarray:
    """(K, N, 2) wave-frequency part of the hulls' positions over the last WINDOW_S s: position less its moving
    average over AVERAGE_S s."""
    k_end = int(round(duration_s / STEP_S))
    t = np.arange(k_end + 1) * STEP_S
    _, vel = reference_track(t, uav.reference, uav.sine_amplitude_m, uav.sine_omega_radps)
    heading = np.unwrap(np.arctan2(vel[:, 1], vel[:, 0]))
    speed = np.hypot(vel[:, 0], vel[:, 1])
    heading_rate = np.gradient(heading, STEP_S)
    boats = FossenUsvs(fossen, len(slots))
    boats.nu[:, 0] = speed[0]
    pose = np.column_stack([slots, np.full(len(slots), heading[0])])
    xy = np.empty((k_end + 1, len(slots), 2))
    xy[0] = pose[:, :2]
    for k in range(k_end):
        mid = (k + 0.5) * STEP_S
        w = heading_rate[k] + HEADING_GAIN * wrap_angle(heading[k] - pose[:, 2])
        force = sea.drift_force(mid, pose[:, :2], pose[:, 2], fossen.length_m, fossen.beam_m)
        pose = boats.step(pose, np.full(len(slots), speed[k]), w, STEP_S, sea.water_velocity(mid, pose[:, :2]),
                          force)
        xy[k + 1] = pose[:, :2]
    n = int(round(AVERAGE_S / STEP_S))
    kernel = np.ones(n) / n
    average = np.apply_along_axis(lambda s: np.convolve(s, kernel, mode="same"), 0, xy)
    window = (t >= t[-1] - WINDOW_S) & (t <= t[-1] - AVERAGE_S / 2)  # where the average is whole
    return (xy - average)[window]


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--config", type=Path, default=ROOT / "config" / "harsh.yaml")
    parser.add_argument("--seeds", type=int, nargs="+", default=[1, 2, 3, 4, 5, 6, 7, 8])
    args = parser.parse_args(argv)
    doc = yaml.safe_load(args.config.read_text())
    sim = {**doc["/**"]["ros__parameters"], **doc["/sim"]["ros__parameters"]}
    if sim.get("usv_dynamics") != "fossen":
        print(f"{args.config}: usv_dynamics is not fossen; this benchmark is for the Fossen plant")
        return 1
    sea_cfg = from_params(SeaConfig, sim, "sea.")
    fossen, uav = from_params(FossenUsvConfig, sim, "fossen."), from_params(UavConfig, sim, "uav.")
    slots = from_params(FormationConfig, sim, "formation.").slots
    duration = float(sim["duration_s"])
    print(f"{args.config.name}: H_s {sea_cfg.hs_m} m, T_p {sea_cfg.tp_s} s, {duration:.0f} s; wave-frequency "
          f"x/y motion of a hull that holds the path's heading and speed, last {WINDOW_S:.0f} s")
    peaks = []
    for seed in args.seeds:
        e = passive_excursion(RandomSea(replace(sea_cfg, seed=seed)), fossen, uav, slots, duration)
        peaks.append(float(np.abs(e).max()))
        print(f"  sea seed {seed}: max {peaks[-1]:.3f} m, RMS {float(np.sqrt(np.mean(e ** 2))):.3f} m")
    print(f"  over {len(peaks)} seeds: max {min(peaks):.3f} to {max(peaks):.3f} m, mean {np.mean(peaks):.3f} m")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
