"""A run's summary, as the launcher writes and prints it: the evaluator's metrics with how the run ran (its wall
time, real-time factor, restarts, the bag's completeness, where the time went, what each node did with its inputs).

Graph and in-process runs share it; `metric_differences` compares two runs on what they computed (RUN_KEYS aside).
"""

from __future__ import annotations

from collections.abc import Collection, Mapping
from pathlib import Path
from typing import Any, Protocol

from hawkeye_eval.step_timing import print_timing

# Summary keys of where and how long a run ran, not what it computed: they differ between any two runs.
RUN_KEYS = frozenset({"wall_time_s", "real_time_factor", "bag", "recording", "scenario", "mode", "timing",
                      "inputs", "links", "parameters"})
# The launcher warns that the loop ran blind when a controller answered more of its frames than this share without
# any of their inputs, or once went this long on no new input.
BLIND_WARN_SHARE = 0.05
BLIND_WARN_S = 0.25


class BagCounts(Protocol):
    """What a recording summary takes of a bag (hawkeye_tools.bag_info.BagInfo)."""

    message_count: int
    topics: Any  # each with .name and .count
    published: Mapping[str, int]  # what the nodes report having published, per topic
    published_by: Mapping[str, Mapping[str, int]]  # node -> topic -> count

    def incomplete(self) -> Mapping[str, Any]: ...


def metric_differences(a: dict, b: dict, ignored: Collection[str] = ()) -> dict[str, tuple]:
    """The keys outside RUN_KEYS and `ignored` on which two runs' summaries differ: key -> (a's, b's)."""
    keys = (a.keys() | b.keys()) - RUN_KEYS - set(ignored)
    return {k: (a.get(k), b.get(k)) for k in sorted(keys) if a.get(k) != b.get(k)}


def recording_summary(info: BagCounts, only: Collection[str] = (), restarted_nodes: Collection[str] = ()) -> dict:
    """Recorded against published messages per topic; `complete` when equal on every topic a node reported (of
    `only`, the topics the recorder was limited to, if given), except those a restarted node (of `restarted_nodes`,
    fully qualified) published: its killed process never reported what it had published."""
    recorded = {t.name: t.count for t in info.topics}
    uncounted = {t for node in restarted_nodes for t in info.published_by.get(node, {})}
    published = {t: n for t, n in info.published.items() if (not only or t in only) and t not in uncounted}
    return {
        "messages": info.message_count,
        "complete": bool(published) and not info.incomplete().keys() & published.keys(),
        "topics": {topic: {"recorded": recorded.get(topic, 0), "published": published.get(topic)}
                   for topic in sorted(recorded.keys() | published.keys())},
    }


def finish_summary(metrics: dict, wall_s: float, config: Path, mode: str, *, bag: Path | None = None,
                   recording: dict | None = None, parameters: Path | None = None, timing: dict | None = None,
                   restarts: Mapping[str, int] | None = None, inputs: dict | None = None,
                   links: dict | None = None) -> dict:
    """The run's summary: the evaluator's metrics, the run's wall time (start-up and shut-down included), the
    real-time factor while stepping, the bag and how complete it is (`recording`, recording_summary's form), the
    scenario and the parameters file the launcher wrote beside it, the mode ("graph" or "in_process"), the restarts
    of each process that respawns (name -> count), where the time went (hawkeye_eval.step_timing; None in process:
    no per-node traces), what each node did with its inputs (`inputs`, step_timing.inputs_summary's form; None in
    process in lockstep, where every stage steps every frame whole) and the links of an in-process run (`links`,
    hawkeye_tools.links.Links.describe)."""
    summary = dict(metrics)
    summary["wall_time_s"] = round(wall_s, 3)
    # Simulated seconds per wall second while the sim was stepping (from its first step to its last).
    summary["real_time_factor"] = round(summary["sim_time_s"] / summary.pop("stepping_wall_time_s"), 3)
    summary["bag"] = str(bag) if bag is not None else None
    if recording is not None:
        summary["recording"] = recording
    summary["scenario"] = str(config)
    summary["parameters"] = str(parameters) if parameters is not None else None
    summary["mode"] = mode
    summary["restarts"] = dict(restarts or {})
    summary["timing"] = timing
    summary["inputs"] = inputs
    if links is not None:
        summary["links"] = links
    return summary


def report(summary: dict, summary_path: Path) -> None:
    """Print the summary as the launcher ends a run: timing, inputs, the table, the bag, where it was written."""
    if summary["timing"]:
        print_timing(summary["timing"])
    if summary.get("inputs"):
        print_inputs(summary["inputs"])
    print_table(summary)
    if summary.get("recording") is not None:
        print_recording(summary["recording"])
    print(f"[bringup] summary written to {summary_path}", flush=True)


def print_recording(rec: dict) -> None:
    counted = {t: c for t, c in rec["topics"].items() if c["published"] is not None}
    uncounted = sorted(set(rec["topics"]) - set(counted))
    if rec["complete"]:
        print(f"[bringup] bag: {rec['messages']} messages; recorded = published on all {len(counted)} topics the "
              f"nodes report" + (f" (not counted: {', '.join(uncounted)})" if uncounted else ""), flush=True)
        return
    lost = ", ".join(f"{t} {c['recorded']}/{c['published']}" for t, c in counted.items()
                     if c["recorded"] != c["published"])
    print(f"[bringup] WARNING: the bag lacks messages (recorded/published): {lost or 'no publisher reports'}",
          flush=True)


def blind_running(inputs: dict) -> list[str]:
    """The nodes that ran blind (BLIND_WARN_SHARE, BLIND_WARN_S), each as a phrase for the launcher's warning."""
    out = []
    for node, what in inputs.items():
        answers = what.get("answers") or {}
        frames, blind, longest = answers.get("frames", 0), answers.get("blind", 0), answers.get("longest_blind_s", 0.0)
        if frames and (blind > BLIND_WARN_SHARE * frames or longest >= BLIND_WARN_S):
            out.append(f"{node} answered {blind} of {frames} frames blind ({100.0 * blind / frames:.0f} %), the "
                       f"longest stretch {longest:.2f} s")
    return out


def print_inputs(inputs: dict) -> None:
    """Per node, how its frames were answered and what it refused; a warning when the loop ran blind."""
    print("[bringup] inputs (frames: whole / in part / again, late / blind, the longest blind stretch; refused)")
    for node, what in inputs.items():
        answers, refused = what.get("answers") or {}, what.get("refused") or {}
        line = f"  {node:22s}"
        if answers.get("frames") or answers.get("whole"):
            line += (f" {answers['frames']:6d}: {answers['whole']} / {answers['partial']} / {answers['corrected']} / "
                     f"{answers['blind']}, {answers['longest_blind_s']:.2f} s;")
        elif not refused:
            continue
        worst = max(refused.items(), key=lambda item: item[1], default=None)
        line += f" refused {sum(refused.values())}" + (f" (most: {worst[0]}, {worst[1]})" if worst else "")
        print(line)
    blind = blind_running(inputs)
    if blind:
        print(f"[bringup] WARNING: the loop ran blind: {'; '.join(blind)}", flush=True)


def print_table(summary: dict) -> None:
    rows = [
        ("convergence time (band %g m)" % summary["band_m"], summary["convergence_time_s"], "s"),
        *[(f"  at +/-{band} m", t, "s") for band, t in summary["convergence_times_s"].items()],
        ("physical bound", summary["physical_bound_s"], "s"),
        ("max |error| after convergence", summary["max_abs_error_after_convergence_m"], "m"),
        ("steady-state max |error| (last 20 s)", summary["steady_state_max_error_m"], "m"),
        ("min separation", summary["min_separation_m"], "m"),
        ("every USV tracked to the end", {True: "yes", False: "no"}.get(summary.get("tracked_to_end")), ""),
        ("saturated commands", summary["saturation_fraction"], ""),
        ("perception RMS error", summary["perception_rms_error_m"], "m"),
        ("heading RMS error", summary["heading_rms_error_rad"], "rad"),
        ("stale commands", summary["stale_commands"], ""),
        ("restarts", ", ".join(f"{name} {n}" for name, n in summary["restarts"].items() if n) or "none", ""),
        ("sim time / wall time of the run", f"{summary['sim_time_s']:.2f} / {summary['wall_time_s']:.2f}", "s"),
        ("real-time factor while stepping", summary["real_time_factor"], ""),
    ]
    print("[bringup] summary")
    for label, value, unit in rows:
        text = "n/a" if value is None else (f"{value:.4g}" if isinstance(value, float) else str(value))
        print(f"  {label:<40} {text} {unit}".rstrip())
