"""Offline analysis of a recorded run: read a rosbag2/MCAP bag back into the evaluator's RunRecord, compute the same
metrics the live evaluator writes, and draw the paper's figures (trajectories Fig. 9/12, formation errors Fig. 10/14,
pixel tracks Fig. 11, velocity commands Fig. 13) with a one-page Markdown report.

Usage: ``python -m hawkeye_eval.analyze BAG_DIR [--out OUT] [--config PARAMS] [--band BAND_M]``; the band and
the command limits are the run's own, from the scenario params file given or else the one the bag keeps (with
neither, the paper's, and a warning). The bag is read by
hawkeye_eval.recorded_run, the figures drawn by hawkeye_eval.plots and the page written by hawkeye_eval.report.
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path
from typing import Any

import numpy as np

from hawkeye_planner.formation import FormationConfig
from hawkeye_bag.messages import MessageDefinitionError
from hawkeye_common.diagnostics import RUN_COMPLETE
from hawkeye_eval.evaluate import run_summary

DEFAULT_BAND_M = 0.005


def analyze(bag_dir: Path, out_dir: Path, band_m: float | None = None, slots: np.ndarray | None = None,
            v_limits: tuple[float, float] = (0.0, 1.5), w_limits: tuple[float, float] = (-10.0, 10.0),
            progress: bool = False) -> dict:
    """The run's metrics as the live evaluator computes them (band_m default 0.005 m; slots default: inferred from
    the bag's references, else FormationConfig's paper slots; limits in m/s and rad/s), written with the plots and
    report.md to out_dir. Returns the metrics dict written to out_dir/metrics.json."""
    # Imported here: matplotlib and rclpy take a while to load and `--help` needs neither.
    from hawkeye_eval.plots import write_plots
    from hawkeye_eval.recorded_run import read_run
    from hawkeye_eval.report import render_report

    bag_dir, out_dir = Path(bag_dir), Path(out_dir)
    band = DEFAULT_BAND_M if band_m is None else float(band_m)
    if not (np.isfinite(band) and band > 0.0):
        raise ValueError(f"band_m must be a positive number of metres, got {band_m!r}")
    run = read_run(bag_dir, progress=progress)
    rec = run.record
    n = rec.usv.shape[1]
    if slots is not None:
        slots_xy, source = np.asarray(slots, dtype=float), "given"
    elif run.slots is not None:
        slots_xy, source = run.slots, "from the bag's references"
    else:
        slots_xy, source = FormationConfig().slots, "paper default"
    if slots_xy.shape != (n, 2):
        raise ValueError(f"slots must have shape ({n}, 2) for the bag's {n} USVs, got {slots_xy.shape}")
    if run.sim_report is None:
        print(f"analyze: the bag holds the run to t = {rec.t[-1]:.2f} s only (no '{RUN_COMPLETE}' report: a "
              "recording cut short?); the metrics are of those steps", file=sys.stderr)
    metrics = run_summary(rec, slots_xy, band, v_limits, w_limits, run.sim_report)
    out_dir.mkdir(parents=True, exist_ok=True)
    (out_dir / "metrics.json").write_text(json.dumps(metrics, indent=2) + "\n", encoding="utf-8")
    write_plots(run, slots_xy, band, metrics["convergence_time_s"], v_limits, w_limits, out_dir)
    (out_dir / "report.md").write_text(render_report(bag_dir, metrics, slots_xy, source, run.dropped_poses),
                                       encoding="utf-8")
    return metrics


def scenario_settings(path: Path) -> dict[str, Any]:
    """band_m, v_limits and w_limits of a scenario params file, as the launcher and the evaluator read them."""
    from hawkeye_common.config import from_params
    from hawkeye_common.scenario import load_scenario
    from hawkeye_common.usv import UsvLimits

    bringup, shared = load_scenario(Path(path))
    limits = from_params(UsvLimits, shared)
    return {"band_m": float(bringup.get("band_m", DEFAULT_BAND_M)),
            "v_limits": (limits.v_min_mps, limits.v_max_mps), "w_limits": (-limits.w_max_radps, limits.w_max_radps)}


def kept_settings(bag_dir: Path, out_dir: Path) -> dict[str, Any]:
    """scenario_settings of the scenario the bag keeps (written to out_dir under its name); with none, the
    paper's, and a warning."""
    from hawkeye_bag.layout import bag_scenario

    kept = bag_scenario(bag_dir)
    if kept is None:
        print(f"analyze: warning: {bag_dir} keeps no scenario and no --config was given: the paper's band "
              f"({DEFAULT_BAND_M} m) and command limits", file=sys.stderr)
        return {}
    name, data = kept
    out_dir.mkdir(parents=True, exist_ok=True)
    (out_dir / name).write_bytes(data)
    print(f"analyze: the run's scenario, {name}, from the bag")
    return scenario_settings(out_dir / name)


def arguments(parser: argparse.ArgumentParser) -> argparse.ArgumentParser:
    """`parser` with `hawkeye analyze`'s arguments (the shell completion builds one tree of every verb)."""
    parser.add_argument("dir", metavar="DIR", type=Path, help="bag directory (metadata.yaml + .mcap)")
    parser.add_argument("--out", type=Path, default=None, help="output directory (default: DIR/../analysis)")
    parser.add_argument("--config", type=Path, default=None,
                        help="the run's scenario params file: its band and command limits (default: the one the "
                        "bag keeps, else the paper's)")
    parser.add_argument("--band", type=float, default=None,
                        help="formation error band of the headline convergence time in m (default: the scenario's, "
                        f"else {DEFAULT_BAND_M})")
    return parser


def main(argv: list[str] | None = None) -> int:
    parser = arguments(argparse.ArgumentParser(prog="hawkeye analyze",
                                               description="Metrics, plots and a report from a recorded Hawk-eye "
                                               "bag."))
    args = parser.parse_args(argv)
    out = args.out if args.out is not None else args.dir.resolve().parent / "analysis"
    try:
        settings = scenario_settings(args.config) if args.config is not None else kept_settings(args.dir, out)
        if args.band is not None:
            settings["band_m"] = args.band
        metrics = analyze(args.dir, out, progress=sys.stderr.isatty(), **settings)
    except (OSError, ValueError, MessageDefinitionError) as exc:
        print(f"analyze: {exc}", file=sys.stderr)
        return 1
    from hawkeye_eval.report import fmt

    print(f"analysis of {metrics['steps']} steps written to {out} (convergence time "
          f"{fmt(metrics['convergence_time_s'])} s)")
    return 0


if __name__ == "__main__":
    sys.exit(main())
