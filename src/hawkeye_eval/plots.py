"""The paper's figures for a recorded run, drawn with matplotlib."""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np
from matplotlib.figure import Figure

from hawkeye_common.camera_model import CameraIntrinsics
from hawkeye_eval import metrics as m
from hawkeye_eval.evaluate import RunRecord
from hawkeye_eval.recorded_run import RecordedRun

PLOTS = {
    "trajectories": "trajectories.png",
    "formation_error": "formation_error.png",
    "pixel_tracks": "pixel_tracks.png",
    "commands": "commands.png",
    "controller_state": "controller_state.png",
}
_STATE_LABELS = {"S": "sliding surface S [m]", "R": "adapted gain R [m/s]", "Pi": "adapted gain Π [1/s]"}


def write_plots(run: RecordedRun, slots: np.ndarray, band_m: float, t_c: float | None,
                v_limits: tuple[float, float], w_limits: tuple[float, float], out_dir: Path) -> None:
    """Every plot of PLOTS into out_dir: slots (N, 2) in m, the band and the convergence time t_c (None if not
    converged) of the formation error plot, and the command limits in m/s and rad/s."""
    rec = run.record
    _plot_trajectories(rec, slots, out_dir / PLOTS["trajectories"])
    _plot_formation_error(rec, slots, band_m, t_c, out_dir / PLOTS["formation_error"])
    _plot_pixel_tracks(run, out_dir / PLOTS["pixel_tracks"])
    _plot_commands(rec, v_limits, w_limits, out_dir / PLOTS["commands"])
    _plot_controller_state(run, out_dir / PLOTS["controller_state"])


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


def _plot_pixel_tracks(run: RecordedRun, path: Path) -> None:
    intr: CameraIntrinsics = run.intrinsics
    true, est = run.pixels_true, run.pixels_est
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


def _plot_controller_state(run: RecordedRun, path: Path) -> None:
    fig = Figure(figsize=(10, 8))
    axes = fig.subplots(len(_STATE_LABELS), 1, sharex=True)
    for ax, (key, label) in zip(axes, _STATE_LABELS.items()):
        data = run.controller_state[key]
        for i in range(data.shape[1]):
            ax.plot(run.t_s, data[:, i, 0], color=_colour(i), lw=1.1, label=f"USV {i + 1} x")
            ax.plot(run.t_s, data[:, i, 1], color=_colour(i), lw=1.1, ls="--", label=f"USV {i + 1} y")
        ax.set_ylabel(label)
        ax.grid(True, alpha=0.3)
    axes[0].set_title("Sliding surfaces and adapted gains per world axis (x solid, y dashed)")
    axes[-1].set_xlabel("t [s]")
    axes[0].legend(fontsize=7, ncol=4)
    fig.savefig(path, dpi=110, bbox_inches="tight")

