"""Where a run's time went, from its nodes' step traces (hawkeye_common.timing): per node, steps a second, CPU per
step (its process's, given once for the nodes of a container), its work per step and when, after the sim published
a step, the node had its inputs and had answered; the sim's step time; and the delay from a step's image (its
stamp: when the sim published the step) to each USV's command arriving at the sim. Times in ms (mean, p50, p99,
max) over the steps after start-up."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np

SIM = "sim"


def load_traces(directory: Path) -> dict[str, dict[str, np.ndarray]]:
    """node name (the trace file's stem: 'camera', 'usv_1.controller') -> its columns."""
    traces = {}
    for path in sorted(directory.glob("*.npz")):
        with np.load(path) as data:
            traces[path.stem] = {key: data[key] for key in data.files}
    return traces


def _percentiles_ms(values_ns: np.ndarray) -> dict[str, float] | None:
    if values_ns.size == 0:
        return None
    p50, p99 = np.percentile(values_ns, [50, 99]) * 1e-6
    return {"mean": round(float(values_ns.mean()) * 1e-6, 3), "p50": round(float(p50), 3),
            "p99": round(float(p99), 3), "max": round(float(values_ns.max()) * 1e-6, 3)}


def _cpu_ms_per_step(trace: dict[str, np.ndarray]) -> float | None:
    cpu = trace["cpu_ns"][trace["cpu_ns"] >= 0]
    if cpu.size < 2:
        return None
    return round(float(cpu[-1] - cpu[0]) / (cpu.size - 1) * 1e-6, 3)


def _rate_hz(ends_ns: np.ndarray) -> float | None:
    """Steps a second the node finished (its `end` marks over their span)."""
    ends = np.sort(ends_ns[ends_ns >= 0])
    return round((ends.size - 1) / float(ends[-1] - ends[0]) * 1e9, 3) if ends.size > 1 and ends[-1] > ends[0] else None


def _since_published(trace: dict[str, np.ndarray], name: str, published: dict[int, int]) -> np.ndarray:
    """ns from the sim's publishing of each step to this node's mark `name` of it."""
    if name not in trace:
        return np.zeros(0, dtype=np.int64)
    values = [t - published[s] for s, t in zip(trace["stamp_ns"].tolist(), trace[name].tolist())
              if t >= 0 and s in published]
    return np.array(values, dtype=np.int64)


def _share_process_cpu(traces: dict[str, dict[str, np.ndarray]], nodes: dict[str, dict]) -> None:
    """Nodes of one process (a container) share its CPU: it is given once, on the first of them, and each of them
    lists them all under `process`."""
    by_pid: dict[int, list[str]] = {}
    for name, trace in traces.items():
        if "pid" in trace:
            by_pid.setdefault(int(trace["pid"]), []).append(name)
    for names in by_pid.values():
        if len(names) > 1:
            for k, name in enumerate(names):
                nodes[name]["process"] = names
                if k:
                    nodes[name]["cpu_ms_per_step"] = None


def timing_summary(traces: dict[str, dict[str, np.ndarray]], skip_steps: int = 20) -> dict:
    """The run's timing (module docstring), leaving out its first `skip_steps` steps (start-up)."""
    sim = traces.get(SIM)
    if sim is None:
        return {}
    ends = sim["end"]
    published = {int(s): int(t) for s, t in zip(sim["stamp_ns"][skip_steps:], ends[skip_steps:]) if t >= 0}
    step = np.diff(ends[skip_steps:][ends[skip_steps:] >= 0])
    nodes = {}
    for name, trace in traces.items():
        keep = np.isin(trace["stamp_ns"], list(published)) if name != "recorder" else slice(skip_steps, None)
        kept = {key: column[keep] for key, column in trace.items() if column.ndim == 1}  # per stamp
        row: dict = {"cpu_ms_per_step": _cpu_ms_per_step(kept), "rate_hz": _rate_hz(kept["end"])}
        done = "answered" if "answered" in kept else "end"  # the answer out, before any extra topics
        if "start" in kept:
            ok = (kept["start"] >= 0) & (kept[done] >= 0)
            row["work_ms"] = _percentiles_ms((kept[done] - kept["start"])[ok])
        if name not in (SIM, "recorder"):
            if "ready" in kept:
                row["ready_after_step_ms"] = _percentiles_ms(_since_published(kept, "ready", published))
            row["answered_after_step_ms"] = _percentiles_ms(_since_published(kept, done, published))
        nodes[name] = row
    _share_process_cpu(traces, nodes)
    acks = [_since_published(sim, key, published) for key in sorted(sim) if key.startswith("ack_")]
    delays = np.concatenate(acks) if acks else np.zeros(0, dtype=np.int64)
    expected = len(published) * len(acks)
    return {"steps": len(published), "step_ms": _percentiles_ms(step),
            "image_to_command_ms": _percentiles_ms(delays),
            "commands_answered": f"{delays.size} of {expected}", "nodes": nodes}


def inputs_summary(traces: dict[str, dict[str, np.ndarray]]) -> dict:
    """What each node did with its inputs, from the notes of its trace (hawkeye_common.node_main.HawkeyeNode
    .trace_notes): by fully qualified name, the frames it stepped whole, in part, again with what came late and
    answered blind (hawkeye_common.stage_runner.AnswerCounts), and the messages it refused, per topic and reason."""
    out = {}
    for name, trace in sorted(traces.items()):
        notes = json.loads(str(trace["notes"])) if "notes" in trace else {}
        if notes.get("answers") or notes.get("refused"):
            out["/" + name.replace(".", "/")] = {key: notes[key] for key in ("answers", "refused") if key in notes}
    return out


def print_timing(timing: dict, title: str = "[bringup] where the time went") -> None:
    """A table of `timing_summary`'s figures."""
    if not timing:
        return

    def fmt(p: dict | None) -> str:
        return "-" if p is None else f"{p['p50']:7.2f} {p['p99']:7.2f}"

    print(f"{title} ({timing['steps']} steps; ms, p50 p99)")
    print(f"  step {fmt(timing['step_ms'])}    image stamp to command {fmt(timing['image_to_command_ms'])}"
          f" ({timing['commands_answered']} answered)")
    print(f"  {'node':22s} {'steps/s':>7s} {'CPU/step':>8s} {'work':>15s} {'inputs at':>15s} {'answered at':>15s}")
    for name, row in timing["nodes"].items():
        cpu, rate = row["cpu_ms_per_step"], row["rate_hz"]
        print(f"  {name:22s} {'-' if rate is None else f'{rate:7.2f}':>7s} {'-' if cpu is None else f'{cpu:8.2f}':>8s}"
              f" {fmt(row.get('work_ms')):>15s} {fmt(row.get('ready_after_step_ms')):>15s}"
              f" {fmt(row.get('answered_after_step_ms')):>15s}")
    shared = {tuple(row["process"]) for row in timing["nodes"].values() if "process" in row}
    for names in sorted(shared):
        print(f"  one process, its CPU on the first: {', '.join(names)}")
