"""Scenario generator: a valid scenario params file from a seed, for sweeps and for trying the system outside the
paper's case.

    hawkeye config generate --seed 7 --usvs 6 --shape ring [--spacing 5] [--perception ideal] [-o FILE]

From a base scenario (config/paper_ideal.yaml or config/paper.yaml, by perception) it sets:
- the formation: N slots around the leader in a shape (`v`, `line`, `ring`, `grid`, or `random` slots), at least
  `spacing` m apart (4 m at the least);
- the starts: random positions inside the camera's view at t = 0 (a margin from its edge), at least 3 m apart, with
  random headings;
- the topology: a random spanning tree rooted at the leader (node 0), plus a few random edges between USVs;
- the duration: the physical bound of the slowest USV on the UAV's path as the sim flies it, with room to converge and
  20 s to hold.
Hull identities are the appearance's defaults for N hulls.
"""

from __future__ import annotations

import argparse
import math
import sys
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
import yaml

from hawkeye_common.config import from_params
from hawkeye_common.flight_plan import FlightPlanConfig
from hawkeye_common.scene import CameraConfig
from hawkeye_common.scenario import read_params_file
from hawkeye_eval.metrics import physical_bound
from hawkeye_planner.formation import FormationConfig
from hawkeye_sim.plant import make_uav
from hawkeye_sim.uav import UavConfig

ROOT = Path(__file__).resolve().parents[2]
SHAPES = ("v", "line", "ring", "grid", "random")
MIN_SPACING_M = 4.0  # slots closer than this leave the hulls (2 m long) too little room to meet their slots
START_SPACING_M = 3.0  # starts at least this far apart (hull centres)
VIEW_MARGIN_M = 6.0  # starts at least this far inside the camera's footprint at t = 0
MAX_USVS = 8
HOLD_S = 20.0  # the run goes on this long after the latest convergence it allows


@dataclass(frozen=True)
class Generated:
    """A generated scenario: its params file content (section -> {"ros__parameters": ...}) and what it was made
    from."""

    params: dict[str, Any]
    seed: int
    n_usv: int
    shape: str
    bound_s: float  # the slowest USV's physical bound on the UAV's path, s


def formation_slots(shape: str, n: int, spacing_m: float, rng: np.random.Generator) -> np.ndarray:
    """(n, 2) slot offsets from the leader in m, at least spacing_m apart, behind or around it."""
    if shape == "v":  # the paper's triangle grown: pairs on two arms opening backwards at 45 degrees
        k = np.arange(n) // 2 + 1
        side = np.where(np.arange(n) % 2 == 0, -1.0, 1.0)
        step = spacing_m / math.sqrt(2.0)  # neighbours on an arm one spacing apart
        return step * np.column_stack([-k, side * k])
    if shape == "line":  # abreast, one spacing behind the leader
        return np.column_stack([np.full(n, -spacing_m), (np.arange(n) - (n - 1) / 2.0) * spacing_m])
    if shape == "ring":  # around the leader, neighbours one spacing apart (at least one spacing from it)
        radius = max(spacing_m, spacing_m / (2.0 * math.sin(math.pi / n))) if n > 1 else spacing_m
        angle = math.pi + 2.0 * math.pi * np.arange(n) / n
        return radius * np.column_stack([np.cos(angle), np.sin(angle)])
    if shape == "grid":  # rows abreast behind the leader
        cols = math.ceil(math.sqrt(n))
        row, col = np.arange(n) // cols, np.arange(n) % cols
        return np.column_stack([-spacing_m * (row + 1), (col - (cols - 1) / 2.0) * spacing_m])
    if shape == "random":
        return _scatter(n, spacing_m, rng, low=(-25.0, -20.0), high=(5.0, 20.0))
    raise ValueError(f"unknown shape {shape!r}; known: {SHAPES}")


def _scatter(n: int, spacing_m: float, rng: np.random.Generator, low: tuple[float, float],
             high: tuple[float, float]) -> np.ndarray:
    """n points uniform in the box [low, high] (m), at least spacing_m apart (rejection sampling)."""
    points: list[np.ndarray] = []
    for _ in range(10000):
        p = rng.uniform(low, high)
        if all(np.hypot(*(p - q)) >= spacing_m for q in points):
            points.append(p)
            if len(points) == n:
                return np.array(points)
    raise RuntimeError(f"could not place {n} points {spacing_m} m apart in the box {low}..{high}")


def spanning_tree(n: int, rng: np.random.Generator, extra_edges: int = 2) -> np.ndarray:
    """(n+1, n+1) adjacency: a random tree rooted at the leader (each USV hears one of the nodes before it), plus
    up to `extra_edges` random edges between USVs; a_ij = 1 when node i sends to node j (Eq. 12)."""
    a = np.zeros((n + 1, n + 1), dtype=int)
    for j in range(1, n + 1):
        a[rng.integers(0, j), j] = 1
    for _ in range(extra_edges):
        i, j = rng.integers(1, n + 1, size=2)
        if i != j:
            a[i, j] = 1
    return a


def uav_path(plan: FlightPlanConfig, uav: UavConfig, t: np.ndarray) -> np.ndarray:
    """The UAV's ground projection (len(t), 2) in m at the times t (s, uniform from 0) as the sim flies it: it
    lags and then outruns its flight plan after the start, which delays when a slot can be kept (physical_bound)."""
    model = make_uav(uav, plan)
    path = np.empty((t.size, 2))
    for k in range(t.size):
        path[k] = model.position[:2]
        if k + 1 < t.size:
            model.step(float(t[k]), float(t[k + 1] - t[k]))
    return path


def generate(seed: int, n_usv: int, shape: str, spacing_m: float = 5.0, perception: str = "ideal",
             base: Path | None = None) -> Generated:
    """A scenario from `seed`: see the module docstring. ValueError on impossible arguments."""
    if not 1 <= n_usv <= MAX_USVS:
        raise ValueError(f"the number of USVs must be 1 to {MAX_USVS}, got {n_usv}")
    if spacing_m < MIN_SPACING_M:
        raise ValueError(f"slots must be at least {MIN_SPACING_M} m apart, got a spacing of {spacing_m} m")
    if perception not in ("ideal", "camera"):
        raise ValueError(f"perception must be 'ideal' or 'camera', got {perception!r}")
    base = base or ROOT / "config" / ("paper_ideal.yaml" if perception == "ideal" else "paper.yaml")
    params = read_params_file(base)
    shared, sim = params["/**"]["ros__parameters"], params["/sim"]["ros__parameters"]
    rng = np.random.default_rng(seed)
    slots = formation_slots(shape, n_usv, spacing_m, rng)
    camera = from_params(CameraConfig, shared, "camera.")
    half = 0.5 * camera.intrinsics.width_px * sim.get("uav.altitude_m", 30.0) / camera.intrinsics.fx
    reach = half - VIEW_MARGIN_M
    starts = _scatter(n_usv, START_SPACING_M, rng, low=(-reach, -reach), high=(reach, reach))
    headings = rng.uniform(-math.pi, math.pi, n_usv)
    adjacency = spanning_tree(n_usv, rng)
    formation = FormationConfig(tuple(float(v) for v in slots.ravel()), tuple(int(v) for v in adjacency.ravel()))
    plan = from_params(FlightPlanConfig, shared, "flight_plan.")
    t = np.arange(0.0, 600.0, 0.05)
    leader = uav_path(plan, from_params(UavConfig, {**shared, **sim}, "uav."), t)  # as the sim sees both sections
    bound = physical_bound(t, leader, formation.slots, starts, float(shared.get("v_max_mps", 1.5)))
    if not np.all(np.isfinite(bound)):
        raise ValueError("a USV cannot reach its slot within 600 s; choose other starts (seed) or slots")
    slowest = float(np.max(bound))
    shared["n_usv"] = n_usv
    shared["formation.slots_m"] = [round(float(v), 3) + 0.0 for v in formation.slots_m]  # + 0.0: no -0.0
    shared["formation.adjacency"] = list(formation.adjacency)
    if perception == "camera":
        shared.pop("appearance.hull_rgb", None)  # the defaults: distinct identities for N hulls
    sim["usv_initial_poses"] = [round(float(v), 3) + 0.0 for v in np.column_stack([starts, headings]).ravel()]
    sim["duration_s"] = float(math.ceil(1.1 * slowest + 5.0 + HOLD_S))
    params["/bringup"]["ros__parameters"]["perception"] = perception
    return Generated(params, seed, n_usv, shape, slowest)


def write(generated: Generated, path: Path) -> None:
    """The scenario as a ROS 2 params file, with a comment saying how it was made."""
    head = (f"# Generated: seed {generated.seed}, {generated.n_usv} USVs, shape {generated.shape}; the slowest USV's "
            f"physical bound on the UAV's path is {generated.bound_s:.2f} s.\n"
            f"# hawkeye config generate --seed {generated.seed} --usvs {generated.n_usv} --shape {generated.shape}\n")
    path.write_text(head + yaml.safe_dump(generated.params, sort_keys=False, default_flow_style=None, width=120))


def arguments(p: argparse.ArgumentParser) -> argparse.ArgumentParser:
    """`p` with `hawkeye config generate`'s arguments (the shell completion builds one tree of every verb)."""
    p.add_argument("--seed", type=int, required=True)
    p.add_argument("--usvs", type=int, default=4, help=f"number of USVs, 1 to {MAX_USVS}")
    p.add_argument("--shape", choices=SHAPES, default="v")
    p.add_argument("--spacing", type=float, default=5.0, help=f"least distance between slots (>= {MIN_SPACING_M} m)")
    p.add_argument("--perception", choices=("ideal", "camera"), default="ideal")
    p.add_argument("-o", "--output", type=Path, help="params file to write (default: standard output)")
    return p


def main(argv: list[str] | None = None) -> int:
    p = arguments(argparse.ArgumentParser(prog="hawkeye config generate", description=__doc__.split("\n\n")[0]))
    args = p.parse_args(argv)
    try:
        generated = generate(args.seed, args.usvs, args.shape, args.spacing, args.perception)
    except (ValueError, RuntimeError) as exc:
        print(f"hawkeye config generate: {exc}", file=sys.stderr)
        return 1
    if args.output is None:
        sys.stdout.write(yaml.safe_dump(generated.params, sort_keys=False, default_flow_style=None, width=120))
    else:
        write(generated, args.output)
        print(f"scenario written to {args.output} (slowest physical bound {generated.bound_s:.2f} s, duration "
              f"{generated.params['/sim']['ros__parameters']['duration_s']:g} s)")
    return 0


if __name__ == "__main__":
    sys.exit(main())
