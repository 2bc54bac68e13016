"""Offline analysis of a recorded run: read a rosbag2/MCAP bag back into the evaluator's RunRecord, compute the same
metrics the live evaluator writes, and draw the paper's figures (trajectories Fig. 9/12, formation errors Fig. 10/14,
pixel tracks Fig. 11, velocity commands Fig. 13) with a one-page Markdown report.

Usage: ``python -m hawkeye_eval.analyze BAG_DIR [--out OUT] [--config PARAMS] [--band BAND_M]``; with the
scenario's params file the band and the command limits are the run's own (else the paper's).
"""

from __future__ import annotations

import argparse
import json
import re
import sys
from pathlib import Path
from typing import Any, TextIO

import numpy as np
from mcap.reader import make_reader
from matplotlib.figure import Figure
from rclpy.serialization import deserialize_message

from hawkeye_common import conversions as cv
from hawkeye_common.topics import CONTROLLER_STATE
from hawkeye_common.camera_model import CameraIntrinsics, camera_rotation, project
from hawkeye_common.scene import CameraConfig
from hawkeye_planner.formation import FormationConfig
from hawkeye_eval import metrics as m
from hawkeye_bag.layout import mcap_file
from hawkeye_bag.messages import MessageDefinitionError, message_class
from hawkeye_eval.evaluate import RunRecord, StepTables, run_summary, table_row, table_rows

RUN_COMPLETE = "sim: run complete"
DEFAULT_BAND_M = 0.005
# Slots inferred from the references (slot joint minus leader) are rounded to this many decimals (1e-9 m) so that
# float noise of the subtraction does not change the metrics.
SLOT_DECIMALS = 9
# A progress bar is only worth drawing for bags with at least this many messages to read.
PROGRESS_MIN_MESSAGES = 1000
PLOTS = {
    "trajectories": "trajectories.png",
    "formation_error": "formation_error.png",
    "pixel_tracks": "pixel_tracks.png",
    "commands": "commands.png",
    "controller_state": "controller_state.png",
}
_STATE_LABELS = {"S": "sliding surface S [m]", "R": "adapted gain R [m/s]", "Pi": "adapted gain Π [1/s]"}

_GT_TOPIC = re.compile(r"^(?P<prefix>.*/)?usv_(?P<i>\d+)/ground_truth/odom$")


class BagContentError(ValueError):
    """The bag lacks what an analysis needs (run-complete report, ground truth of every step, ...)."""


class _Progress:
    """A text progress bar drawn in place on `stream` (no dependency)."""

    def __init__(self, total: int, enabled: bool, stream: TextIO = sys.stderr, width: int = 40) -> None:
        self.total, self.enabled, self.stream, self.width = max(total, 1), enabled, stream, width
        self.count = 0
        self._shown = -1

    def step(self) -> None:
        self.count += 1
        if not self.enabled:
            return
        percent = min(100, 100 * self.count // self.total)
        if percent != self._shown:
            self._shown = percent
            filled = self.width * percent // 100
            self.stream.write(f"\rreading bag [{'#' * filled}{'.' * (self.width - filled)}] {percent:3d}% "
                              f"{self.count}/{self.total}")
            self.stream.flush()

    def close(self) -> None:
        if self.enabled and self._shown >= 0:
            self.stream.write("\n")
            self.stream.flush()


def _infer_slots(ref_slot: np.ndarray, leader_xy: np.ndarray) -> np.ndarray | None:
    """Slot offsets delta_i (N, 2) in m from reference slot joints minus the leader, or None if a USV has no
    reference or the offsets change during the run."""
    offsets = np.round(ref_slot - leader_xy[:, None, :], SLOT_DECIMALS)
    slots = np.empty(offsets.shape[1:])
    for i in range(offsets.shape[1]):
        rows = offsets[:, i][np.all(np.isfinite(offsets[:, i]), axis=1)]
        if len(rows) == 0 or np.any(np.abs(rows - rows[0]) > 10.0 ** -SLOT_DECIMALS):
            return None
        slots[i] = rows[0]
    return slots


def read_run(bag_dir: Path, progress: bool = False) -> tuple[RunRecord, dict]:
    """The run's RunRecord, built exactly as the live evaluator builds it, and a dict of extras for plots.

    Rows are the header stamps (ns) that have UAV odometry and ground truth and are <= the stamp of the sim's
    "sim: run complete" report; a re-sent step simply overwrites its identical row. Extras: "t_s" (K,),
    "uav_xyz" (K, 3) m, "uav_yaw" (K,) rad, "ref_slot_xy" and "ref_point_xy" (K, N, 2) m, "pixels_true" and
    "pixels_est" (K, N, 2) px (hull centres projected through the nadir gimbal camera at the UAV), "intrinsics",
    "sim_report" (dict of str), "final_stamp_ns", "slots" (N, 2) m inferred from the references or None,
    "controller_state" ({"S", "R", "Pi"} -> (K, N, 2) per world axis, NaN where a controller published none),
    "dropped_poses" (malformed pose reports skipped) and "topic_prefix". Raises BagContentError if the run-complete
    report is missing or ground truth of some step is.
    """
    path = mcap_file(bag_dir)
    uav: dict[int, np.ndarray] = {}
    ref_slot: dict[int, np.ndarray] = {}
    ref_point: dict[int, np.ndarray] = {}
    state: dict[str, dict[int, np.ndarray]] = {key: {} for key in _STATE_LABELS}
    sim_report: dict[str, str] | None = None
    final_stamp: int | None = None
    intrinsics: CameraIntrinsics | None = None
    dropped = 0
    with open(path, "rb") as stream:
        reader = make_reader(stream)
        summary = reader.get_summary()
        if summary is None:
            raise BagContentError(f"'{path}' has no MCAP summary section (unfinished recording?)")
        topics = {ch.topic for ch in summary.channels.values()}
        gt = {t: _GT_TOPIC.match(t) for t in topics}
        gt = {t: g for t, g in gt.items() if g is not None}
        if not gt:
            raise BagContentError(f"bag '{bag_dir}' has no usv_<i>/ground_truth/odom topic")
        prefixes = {g.group("prefix") or "" for g in gt.values()}
        if len(prefixes) != 1:
            raise BagContentError(f"bag '{bag_dir}' holds USV topics under several namespaces: {sorted(prefixes)}")
        prefix = prefixes.pop()
        ids = sorted(int(g.group("i")) for g in gt.values())
        n = len(ids)
        if ids != list(range(1, n + 1)):
            raise BagContentError(f"USV ground-truth topics are numbered {ids}, expected 1..{n}")
        tables = StepTables(n)
        base = prefix if prefix.startswith("/") else "/" + prefix
        handlers: dict[str, tuple[str, int]] = {
            f"{base}uav/odom": ("uav", -1),
            "/diagnostics": ("diag", -1),
            f"{base}uav/camera/camera_info": ("info", -1),
        }
        for i in range(n):
            name = f"{base}usv_{i + 1}/"
            handlers |= {name + "ground_truth/odom": ("gt", i), name + "pose": ("pose", i),
                         name + "lockstep/ack": ("ack", i), name + "reference": ("ref", i)}
            handlers |= {f"{name}controller/{suffix}": (key, i) for key, suffix in CONTROLLER_STATE.items()}
        wanted = [t for t in handlers if t in topics]
        counts = summary.statistics.channel_message_counts if summary.statistics else {}
        total = sum(counts.get(cid, 0) for cid, ch in summary.channels.items() if ch.topic in handlers)
        bar = _Progress(total, progress and total >= PROGRESS_MIN_MESSAGES)
        try:
            for schema, channel, message in reader.iter_messages(topics=wanted):
                bar.step()
                kind, i = handlers[channel.topic]
                msg = deserialize_message(message.data, message_class(schema.name))
                if kind == "diag":
                    for status in msg.status:
                        if status.name == RUN_COMPLETE and sim_report is None:
                            sim_report = {kv.key: kv.value for kv in status.values}
                            final_stamp = cv.to_ns(msg.header.stamp)
                    continue
                if kind == "info":
                    if intrinsics is None:
                        # CameraInfo uses ROS's pixel-centre convention: cx_ros = cx - 0.5 (conversions).
                        intrinsics = CameraIntrinsics(int(msg.width), int(msg.height), float(msg.k[0]),
                                                      float(msg.k[4]), float(msg.k[2]) + 0.5, float(msg.k[5]) + 0.5)
                    continue
                stamp = cv.to_ns(msg.header.stamp)
                if kind == "uav":
                    p = msg.pose.pose.position
                    tables.set_leader(stamp, (p.x, p.y))
                    uav[stamp] = np.array([p.x, p.y, p.z, cv.euler_from_quaternion(msg.pose.pose.orientation)[2]])
                elif kind == "gt":
                    tables.set_usv(stamp, i, cv.odometry_pose2d(msg))
                elif kind == "pose":
                    try:
                        pose = cv.pose2d(msg)
                    except cv.MessageError:
                        dropped += 1  # the evaluator drops these too
                        continue
                    if pose is not None:
                        tables.set_estimate(stamp, i, pose)
                elif kind == "ack":
                    tables.set_command(stamp, i, msg.twist.linear.x, msg.twist.angular.z)
                elif kind in state:
                    table_row(state[kind], stamp, (n, 2))[i] = (msg.vector.x, msg.vector.y)
                else:
                    try:
                        ref = cv.reference(msg)
                    except cv.MessageError:
                        continue
                    table_row(ref_slot, stamp, (n, 2))[i] = ref.slot
                    table_row(ref_point, stamp, (n, 2))[i] = ref.point
        finally:
            bar.close()
    if sim_report is None or final_stamp is None:
        raise BagContentError(f"bag '{bag_dir}' has no '{RUN_COMPLETE}' report on /diagnostics (run not finished?)")
    stamps = tables.steps(final_stamp)
    expected = int(sim_report["steps"]) + 1
    if len(stamps) != expected:
        raise BagContentError(f"bag has UAV odometry and ground truth for {len(stamps)} of {expected} steps")
    rec = tables.record(stamps)
    if intrinsics is None:
        intrinsics = CameraConfig().intrinsics
    uav_rows = np.array([uav[s] for s in stamps])
    pixels_true, pixels_est = np.full((len(stamps), n, 2), np.nan), np.full((len(stamps), n, 2), np.nan)
    for k, (x, y, z, yaw) in enumerate(uav_rows):
        cam_pos, r_wc = np.array([x, y, z]), camera_rotation(yaw=float(yaw))  # nadir gimbal keeps only yaw
        for rows, out in ((rec.usv, pixels_true), (rec.est, pixels_est)):
            points = np.column_stack([rows[k, :, :2], np.zeros(n)])  # hull centres on the water plane z = 0
            out[k] = project(points, cam_pos, r_wc, intrinsics)[0]
    ref_slot_rows = table_rows(ref_slot, stamps, (n, 2))
    extras: dict[str, Any] = {
        "t_s": rec.t,
        "uav_xyz": uav_rows[:, :3],
        "uav_yaw": uav_rows[:, 3],
        "ref_slot_xy": ref_slot_rows,
        "ref_point_xy": table_rows(ref_point, stamps, (n, 2)),
        "pixels_true": pixels_true,
        "pixels_est": pixels_est,
        "intrinsics": intrinsics,
        "sim_report": sim_report,
        "final_stamp_ns": final_stamp,
        "slots": _infer_slots(ref_slot_rows, rec.leader_xy),
        "controller_state": {key: table_rows(rows, stamps, (n, 2)) for key, rows in state.items()},
        "dropped_poses": dropped,
        "topic_prefix": base,
    }
    return rec, extras


# --- plots -------------------------------------------------------------------------------------------------------
def _colour(i: int) -> str:
    return f"C{i % 10}"


def _plot_trajectories(rec: RunRecord, slots: np.ndarray, path: Path) -> None:
    fig = Figure(figsize=(7, 6))
    ax = fig.add_subplot()
    ax.plot(rec.leader_xy[:, 0], rec.leader_xy[:, 1], "k--", lw=1.2, label="UAV ground projection")
    ax.plot(*rec.leader_xy[0], "ko", ms=5)
    for i in range(rec.usv.shape[1]):
        xy = rec.usv[:, i, :2]
        ax.plot(xy[:, 0], xy[:, 1], color=_colour(i), lw=1.5, label=f"USV {i + 1}")
        ax.plot(*xy[0], "o", color=_colour(i), ms=5)
        ax.plot(*xy[-1], "s", color=_colour(i), ms=6)
    final_slots = rec.leader_xy[-1] + slots
    ax.plot(final_slots[:, 0], final_slots[:, 1], "kx", ms=8, label="final slots")
    ax.set(xlabel="x (east) [m]", ylabel="y (north) [m]", title="Trajectories (o start, s end)")
    ax.set_aspect("equal", adjustable="datalim")
    ax.grid(True, alpha=0.3)
    ax.legend(fontsize=8)
    fig.savefig(path, dpi=110, bbox_inches="tight")


def _plot_formation_error(rec: RunRecord, slots: np.ndarray, band_m: float, t_c: float | None, path: Path) -> None:
    errors = m.formation_errors(rec.leader_xy, rec.usv[:, :, :2], slots)
    fig = Figure(figsize=(11, 7))
    axes = fig.subplots(2, 2, sharex=True)
    for col, comp in enumerate("xy"):
        for row in range(2):
            ax = axes[row, col]
            for i in range(errors.shape[1]):
                ax.plot(rec.t, errors[:, i, col], color=_colour(i), lw=1.2, label=f"USV {i + 1}")
            for sign in (1, -1):
                ax.axhline(sign * band_m, color="r", ls=":", lw=1, label=f"±{band_m:g} m band" if sign > 0 else None)
            if t_c is not None:
                ax.axvline(t_c, color="k", ls="--", lw=1, label=f"t_c = {t_c:.2f} s")
            ax.grid(True, alpha=0.3)
            ax.set_ylabel(f"e_{comp} [m]" + (" (zoom)" if row else ""))
        axes[1, col].set_ylim(-4 * band_m, 4 * band_m)  # the band is invisible at full scale
        axes[1, col].set_xlabel("t [s]")
        axes[0, col].set_title(f"Formation error {comp}")
    axes[0, 0].legend(fontsize=8)
    fig.savefig(path, dpi=110, bbox_inches="tight")


def _plot_pixel_tracks(extras: dict, path: Path) -> None:
    intr: CameraIntrinsics = extras["intrinsics"]
    true, est = extras["pixels_true"], extras["pixels_est"]
    fig = Figure(figsize=(6.5, 6.5))
    ax = fig.add_subplot()
    stride = max(1, len(true) // 60)
    for i in range(true.shape[1]):
        ax.plot(true[:, i, 0], true[:, i, 1], color=_colour(i), lw=1.3, label=f"USV {i + 1} true")
        ax.plot(est[::stride, i, 0], est[::stride, i, 1], ".", color=_colour(i), ms=4)
        ax.plot(*true[0, i], "o", color=_colour(i), ms=5)
    ax.plot([], [], "k.", label="estimates")
    ax.add_patch(_image_frame(intr))
    ax.set(xlim=(0, intr.width_px), ylim=(intr.height_px, 0), xlabel="u [px]", ylabel="v [px]",
           title=f"USV pixel tracks ({intr.width_px}x{intr.height_px} image, o start)")
    ax.set_aspect("equal")
    ax.grid(True, alpha=0.3)
    ax.legend(fontsize=8)
    fig.savefig(path, dpi=110, bbox_inches="tight")


def _image_frame(intr: CameraIntrinsics) -> Any:
    from matplotlib.patches import Rectangle

    return Rectangle((0, 0), intr.width_px, intr.height_px, fill=False, ec="k", lw=1)


def _plot_commands(rec: RunRecord, v_limits: tuple[float, float], w_limits: tuple[float, float], path: Path) -> None:
    fig = Figure(figsize=(10, 6.5))
    ax_v, ax_w = fig.subplots(2, 1, sharex=True)
    for ax, data, limits, label in ((ax_v, rec.v, v_limits, "v [m/s]"), (ax_w, rec.w, w_limits, "ω [rad/s]")):
        for i in range(data.shape[1]):
            ax.plot(rec.t, data[:, i], color=_colour(i), lw=1.1, label=f"USV {i + 1}")
        for j, lim in enumerate(limits):
            ax.axhline(lim, color="r", ls="--", lw=1, label="limits" if j == 0 else None)
        ax.set_ylabel(label)
        ax.grid(True, alpha=0.3)
    ax_v.set_title("Velocity commands")
    ax_w.set_xlabel("t [s]")
    ax_v.legend(fontsize=8, ncol=3)
    fig.savefig(path, dpi=110, bbox_inches="tight")


def _plot_controller_state(rec: RunRecord, extras: dict, path: Path) -> None:
    fig = Figure(figsize=(10, 8))
    axes = fig.subplots(len(_STATE_LABELS), 1, sharex=True)
    for ax, (key, label) in zip(axes, _STATE_LABELS.items()):
        data = extras["controller_state"][key]
        for i in range(data.shape[1]):
            ax.plot(rec.t, data[:, i, 0], color=_colour(i), lw=1.1, label=f"USV {i + 1} x")
            ax.plot(rec.t, data[:, i, 1], color=_colour(i), lw=1.1, ls="--", label=f"USV {i + 1} y")
        ax.set_ylabel(label)
        ax.grid(True, alpha=0.3)
    axes[0].set_title("Sliding surfaces and adapted gains per world axis (x solid, y dashed)")
    axes[-1].set_xlabel("t [s]")
    axes[0].legend(fontsize=7, ncol=4)
    fig.savefig(path, dpi=110, bbox_inches="tight")


def _fmt(value: Any) -> str:
    if isinstance(value, float):
        return f"{value:.6g}"
    if isinstance(value, dict):
        return ", ".join(f"{k}: {_fmt(v)}" for k, v in value.items())
    if isinstance(value, list):
        return "[" + ", ".join(_fmt(v) for v in value) + "]"
    return "—" if value is None else str(value)


def _report(bag_dir: Path, metrics: dict, slots: np.ndarray, slots_source: str, extras: dict) -> str:
    lines = [
        "# Hawk-eye run analysis",
        "",
        f"Bag: `{bag_dir}` — {metrics['steps']} steps, {metrics['n_usv']} USVs, "
        f"{_fmt(metrics['sim_time_s'])} s simulated ({metrics['pacing']} pacing). "
        f"Slots ({slots_source}): {_fmt(np.round(slots, 6).tolist())} m.",
        "",
        "| metric | value |",
        "|---|---|",
        *(f"| {key} | {_fmt(value)} |" for key, value in metrics.items()),
        "",
        f"![Trajectories]({PLOTS['trajectories']}) ![Formation error]({PLOTS['formation_error']})",
        "",
        f"![Pixel tracks]({PLOTS['pixel_tracks']}) ![Velocity commands]({PLOTS['commands']})",
        "",
        f"![Sliding surfaces and adapted gains]({PLOTS['controller_state']})",
        "",
    ]
    if extras["dropped_poses"]:
        lines.insert(3, f"{extras['dropped_poses']} malformed pose reports were dropped.\n")
    return "\n".join(lines)


def analyze(bag_dir: Path, out_dir: Path, band_m: float | None = None, slots: np.ndarray | None = None,
            v_limits: tuple[float, float] = (0.0, 1.5), w_limits: tuple[float, float] = (-10.0, 10.0),
            progress: bool = False) -> dict:
    """The run's metrics as the live evaluator computes them (band_m default 0.005 m; slots default: inferred from
    the bag's references, else FormationConfig's paper slots; limits in m/s and rad/s), written with the plots and
    report.md to out_dir. Returns the metrics dict written to out_dir/metrics.json."""
    bag_dir, out_dir = Path(bag_dir), Path(out_dir)
    band = DEFAULT_BAND_M if band_m is None else float(band_m)
    if not (np.isfinite(band) and band > 0.0):
        raise ValueError(f"band_m must be a positive number of metres, got {band_m!r}")
    rec, extras = read_run(bag_dir, progress=progress)
    n = rec.usv.shape[1]
    if slots is not None:
        slots_xy, source = np.asarray(slots, dtype=float), "given"
    elif extras["slots"] is not None:
        slots_xy, source = extras["slots"], "from the bag's references"
    else:
        slots_xy, source = FormationConfig().slots, "paper default"
    if slots_xy.shape != (n, 2):
        raise ValueError(f"slots must have shape ({n}, 2) for the bag's {n} USVs, got {slots_xy.shape}")
    metrics = run_summary(rec, slots_xy, band, v_limits, w_limits, extras["sim_report"])
    out_dir.mkdir(parents=True, exist_ok=True)
    (out_dir / "metrics.json").write_text(json.dumps(metrics, indent=2) + "\n", encoding="utf-8")
    _plot_trajectories(rec, slots_xy, out_dir / PLOTS["trajectories"])
    _plot_formation_error(rec, slots_xy, band, metrics["convergence_time_s"], out_dir / PLOTS["formation_error"])
    _plot_pixel_tracks(extras, out_dir / PLOTS["pixel_tracks"])
    _plot_commands(rec, v_limits, w_limits, out_dir / PLOTS["commands"])
    _plot_controller_state(rec, extras, out_dir / PLOTS["controller_state"])
    (out_dir / "report.md").write_text(_report(bag_dir, metrics, slots_xy, source, extras), encoding="utf-8")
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


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(prog="hawkeye analyze",
                                     description="Metrics, plots and a report from a recorded Hawk-eye bag.")
    parser.add_argument("dir", metavar="DIR", type=Path, help="bag directory (metadata.yaml + .mcap)")
    parser.add_argument("--out", type=Path, default=None, help="output directory (default: DIR/../analysis)")
    parser.add_argument("--config", type=Path, default=None,
                        help="the run's scenario params file: its band and command limits (default: the paper's)")
    parser.add_argument("--band", type=float, default=None,
                        help="formation error band of the headline convergence time in m (default: the scenario's, "
                        f"else {DEFAULT_BAND_M})")
    args = parser.parse_args(argv)
    out = args.out if args.out is not None else args.dir.resolve().parent / "analysis"
    try:
        settings = {} if args.config is None else scenario_settings(args.config)
        if args.band is not None:
            settings["band_m"] = args.band
        metrics = analyze(args.dir, out, progress=sys.stderr.isatty(), **settings)
    except (OSError, ValueError, MessageDefinitionError) as exc:
        print(f"analyze: {exc}", file=sys.stderr)
        return 1
    print(f"analysis of {metrics['steps']} steps written to {out} (convergence time "
          f"{_fmt(metrics['convergence_time_s'])} s)")
    return 0


if __name__ == "__main__":
    sys.exit(main())
