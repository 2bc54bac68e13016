"""Controller comparison: run scenarios with each control law (the fuzzy adaptive SMC and its baselines), same
seeds, and print one Markdown table of the summaries.

    python3 scripts/compare_controllers.py [--scenarios config/paper_waves_ideal.yaml ...] [--laws fsmc smc p]
        [--out results/compare] [--graph]

Each run is `hawkeye_tools.bringup --in-process` (with `--graph`: the multi-process launcher, `--no-record`; the
same results) on a copy of the scenario whose `/**/controller` section also sets `law`; the summaries are kept in
OUT/<scenario>_<law>.json and the table in OUT/table.md.
"""

from __future__ import annotations

import argparse
import json
import subprocess
import sys
from pathlib import Path

import yaml

from hawkeye_control.baselines import LAWS

ROOT = Path(__file__).resolve().parents[2]
DEFAULT_SCENARIOS = ("config/paper_ideal.yaml", "config/paper_waves_ideal.yaml", "config/paper_waves.yaml")
# (column label, value from a launcher summary)
COLUMNS = (
    ("t_c +/-0.05 m [s]", lambda s: s["convergence_times_s"]["0.05"]),
    ("t_c +/-0.005 m [s]", lambda s: s["convergence_time_s"]),
    ("steady-state max [mm]", lambda s: 1e3 * s["steady_state_max_error_m"]),
    ("steady-state RMS [mm]", lambda s: 1e3 * s["steady_state_rms_error_m"]),
    ("effort: mean v²+w²", lambda s: s["control_effort"]),
    ("chattering: mean abs change of w per step [rad/s]", lambda s: s["chattering_radps_per_step"]),
)


def with_law(scenario: Path, law: str, out: Path) -> Path:
    """A copy of the scenario params file with `law` set for every controller."""
    data = yaml.safe_load(scenario.read_text())
    section = data.setdefault("/**/controller", {}).setdefault("ros__parameters", {})
    section["law"] = law
    path = out / f"{scenario.stem}_{law}.yaml"
    path.write_text(yaml.safe_dump(data, sort_keys=False))
    return path


def run(scenario: Path, law: str, out: Path, domain_id: int | None, graph: bool = False) -> dict:
    params = with_law(scenario, law, out)
    summary = out / f"{scenario.stem}_{law}.json"
    argv = [sys.executable, "-m", "hawkeye_tools.bringup", "--config", str(params), "--summary", str(summary)]
    if graph:
        argv += ["--no-record"] + ([] if domain_id is None else ["--domain-id", str(domain_id)])
    else:
        argv.append("--in-process")
    proc = subprocess.run(argv, cwd=ROOT, capture_output=True, text=True)
    if proc.returncode != 0:
        raise RuntimeError(f"{scenario.name} with law {law} failed ({proc.returncode}):\n{proc.stdout[-2000:]}")
    return json.loads(summary.read_text())


def _cell(value: float | None) -> str:
    return "n/a" if value is None else f"{value:.4g}"


def table(rows: list[tuple[str, str, dict]]) -> str:
    head = "| scenario | law | " + " | ".join(label for label, _ in COLUMNS) + " |"
    lines = [head, "|" + " --- |" * (len(COLUMNS) + 2)]
    for scenario, law, summary in rows:
        lines.append(f"| {scenario} | {law} | " + " | ".join(_cell(get(summary)) for _, get in COLUMNS) + " |")
    return "\n".join(lines) + "\n"


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(prog="compare_controllers", description=__doc__.split("\n\n")[0])
    p.add_argument("--scenarios", nargs="+", type=Path, default=[ROOT / s for s in DEFAULT_SCENARIOS])
    p.add_argument("--laws", nargs="+", choices=LAWS, default=list(LAWS))
    p.add_argument("--out", type=Path, default=ROOT / "results" / "compare")
    p.add_argument("--graph", action="store_true", help="run through the multi-process launcher (the same results)")
    p.add_argument("--domain-id", type=int, default=None, help="ROS_DOMAIN_ID of the graph's runs")
    args = p.parse_args(argv)
    args.out.mkdir(parents=True, exist_ok=True)
    rows = []
    for scenario in args.scenarios:
        for law in args.laws:
            print(f"[compare] {scenario.name} with {law} ...", file=sys.stderr, flush=True)
            try:
                summary = run(scenario.resolve(), law, args.out, args.domain_id, args.graph)
            except RuntimeError as exc:
                print(f"[compare] {exc}", file=sys.stderr)
                return 1
            rows.append((scenario.name, law, summary))
    text = table(rows)
    (args.out / "table.md").write_text(text)
    sys.stdout.write(text)
    return 0


if __name__ == "__main__":
    sys.exit(main())
