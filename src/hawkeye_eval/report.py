"""The one-page Markdown report of a recorded run: its metrics and plots."""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np

from hawkeye_eval.plots import PLOTS


def fmt(value: Any) -> str:
    """A metric value as the report shows it: floats to 6 significant digits, None as a dash."""
    if isinstance(value, float):
        return f"{value:.6g}"
    if isinstance(value, dict):
        return ", ".join(f"{k}: {fmt(v)}" for k, v in value.items())
    if isinstance(value, list):
        return "[" + ", ".join(fmt(v) for v in value) + "]"
    return "—" if value is None else str(value)


def render_report(bag_dir: Path, metrics: dict, slots: np.ndarray, slots_source: str, dropped_poses: int) -> str:
    """report.md of the run in bag_dir: its metrics, slots (N, 2) in m and where they come from, the plots of
    PLOTS (next to the report) and the number of malformed pose reports dropped."""
    lines = [
        "# Hawk-eye run analysis",
        "",
        f"Bag: `{bag_dir}` — {metrics['steps']} steps, {metrics['n_usv']} USVs, "
        + (f"{fmt(metrics['sim_time_s'])} s simulated ({metrics['pacing']} pacing). " if metrics["pacing"] else
           "a run the bag does not hold to its end (no run-complete report: a recording cut short). ")
        + f"Slots ({slots_source}): {fmt(np.round(slots, 6).tolist())} m.",
        "",
        "| metric | value |",
        "|---|---|",
        *(f"| {key} | {fmt(value)} |" for key, value in metrics.items()),
        "",
        f"![Trajectories]({PLOTS['trajectories']}) ![Formation error]({PLOTS['formation_error']})",
        "",
        f"![Pixel tracks]({PLOTS['pixel_tracks']}) ![Velocity commands]({PLOTS['commands']})",
        "",
        f"![Sliding surfaces and adapted gains]({PLOTS['controller_state']})",
        "",
    ]
    if dropped_poses:
        lines.insert(3, f"{dropped_poses} malformed pose reports were dropped.\n")
    return "\n".join(lines)
