"""The scenario over a lossy radio: the UAV, each boat and the world on hosts of their own (hawkeye_tools.hosts,
network namespaces of this machine), every packet between the UAV and a boat lost with probability `--loss`.

Runs `scripts/bringup.py` with each node started on its host (`--prefix ...=ip netns exec ...`), then prints the
launcher's exit code, what the radio carried and lost (packets per direction, counted where they arrive), and the
run's figures: when the formation was within +/-0.02 m for good against 1.2x the physical bound, its steady-state
error (the last 20 s), the closest two hulls came and the stale commands. With `--single-host` it first runs the
same scenario on this host alone (loopback, the usual environment) and says whether the two summaries agree on
every metric. Needs root (CI runs as root; Debian: apt-get install iproute2 iptables).

    sudo .venv/bin/python benchmarks/weak_link.py --loss 30 [--pacing realtime|lockstep] [--config config/paper.yaml]
        [--duration S] [--single-host] [--summary PATH] [--bag DIR] [--domain-id 96] [--log PATH]

Its lockstep comparison is checked by test/bench/test_weak_link_equality.py (`python3 scripts/test.py -m
bench`).
"""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
import tempfile
from pathlib import Path

from hawkeye_common.scenario import load_scenario
from hawkeye_eval.summary import metric_differences
from hawkeye_tools.hosts import Hosts, HostsError, environment, unavailable
from hawkeye_tools.scenario_nodes import scenario_nodes

ROOT = Path(__file__).resolve().parents[1]


def bringup_argv(args: argparse.Namespace, summary: Path, bag: Path, prefixes: list[str]) -> list[str]:
    return [sys.executable, "-m", "hawkeye_tools.bringup", "--config", str(args.config), "--summary",
            str(summary), "--bag", str(bag), "--domain-id", str(args.domain_id),
            *(["--duration", str(args.duration)] if args.duration else []),
            *(["--realtime"] if args.pacing == "realtime" else []), *prefixes]


def run(argv: list[str], env: dict[str, str], log: Path | None) -> int:
    with (log.open("a") if log else open(os.devnull, "w")) as out:
        return subprocess.run(argv, cwd=ROOT, env=env, stdout=out, stderr=subprocess.STDOUT).returncode


def describe(s: dict, n_usv: int) -> str:
    back = s["convergence_times_s"].get("0.02")
    bound = s["physical_bound_s"]
    within = "n/a" if back is None or bound is None else f"{back / bound:.3f}x the bound"
    return (f"within +/-0.02 m for good from t = {'never' if back is None else f'{back:.2f} s'} (bound "
            f"{bound} s: {within}); steady-state max error (last 20 s) {1000 * s['steady_state_max_error_m']:.2f} "
            f"mm; hulls at least {s['min_separation_m']:.2f} m apart; stale commands {s['stale_commands']} of "
            f"{s['steps'] * n_usv}; steps re-sent {s['resent_steps']}; bag complete "
            f"{s.get('recording', {}).get('complete')}")


def main() -> int:
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("--loss", type=float, required=True, metavar="PERCENT",
                   help="share of the radio's packets lost, each direction, in percent (0 <= P < 100)")
    p.add_argument("--pacing", choices=("realtime", "lockstep"), default="realtime")
    p.add_argument("--config", type=Path, default=ROOT / "config" / "paper.yaml")
    p.add_argument("--duration", type=float, help="simulated s (default: the scenario's)")
    p.add_argument("--single-host", action="store_true", help="also run on one host first and compare the summaries")
    p.add_argument("--summary", type=Path, help="write the split run's summary JSON here")
    p.add_argument("--bag", type=Path, help="record the split run's bag here (default: a temporary one)")
    p.add_argument("--domain-id", type=int, default=96)
    p.add_argument("--log", type=Path, help="append the launchers' output here")
    args = p.parse_args()
    if not 0.0 <= args.loss < 100.0:
        p.error("--loss must be in [0, 100)")
    reason = unavailable()
    if reason:
        print(f"weak_link: {reason}", file=sys.stderr)
        return 2
    args.config = args.config.resolve()
    bringup, shared = load_scenario(args.config)
    n_usv = int(shared["n_usv"])
    work = Path(tempfile.mkdtemp(prefix="weak_link_"))
    single = None
    if args.single_host:
        code = run(bringup_argv(args, work / "single.json", work / "single_bag", []), dict(os.environ), args.log)
        print(f"single host: launcher exit {code}", flush=True)
        if code != 0:
            return 1
        single = json.loads((work / "single.json").read_text())
        print(f"single host: {describe(single, n_usv)}", flush=True)
    summary = args.summary or work / "split.json"
    specs = scenario_nodes(bringup.get("perception", "camera"), n_usv, record=True)
    try:
        with Hosts(n_usv, args.loss / 100.0) as hosts:
            code = run(bringup_argv(args, summary, args.bag or work / "split_bag", hosts.prefix_options(specs)),
                       environment(dict(os.environ), args.domain_id), args.log)
            radio = hosts.radio_counts()
    except HostsError as exc:
        print(f"weak_link: {exc}", file=sys.stderr)
        return 2
    print(f"split across hosts, {args.loss:g} % loss on the radio, {args.pacing}: launcher exit {code}")
    for link, (arrived, dropped) in radio.items():
        print(f"  {link}: {arrived} packets arrived, {dropped} dropped ({100 * dropped / max(arrived, 1):.1f} %)")
    if code != 0 or not summary.exists():
        return 1
    split = json.loads(summary.read_text())
    print(f"split: {describe(split, n_usv)}")
    status = 0
    if single is not None:
        diff = metric_differences(single, split, ignored={"resent_steps"})
        print("the split run's metrics equal the single host's" if not diff else
              "the metrics differ from the single host's: " + "; ".join(f"{k} {a} vs {b}" for k, (a, b) in
                                                                         diff.items()))
        status = 0 if not diff or args.pacing == "realtime" else 1
    subprocess.run(["rm", "-rf", str(work)])
    return status


if __name__ == "__main__":
    try:
        sys.exit(main())
    except KeyboardInterrupt:  # the launcher has stopped its nodes, and the hosts are gone
        sys.exit(130)
