"""The world's step (pure; no clock, no ROS): the sim's settings and its plant (hawkeye_sim.plant), the commands
each USV's autopilot takes within a step, and the plant advanced under them.

A USV's autopilot takes at most `max_commands_per_step` cmd_vel per published step (a re-sent step counts afresh)
and refuses the rest (TOO_MANY_COMMANDS), so that a flood cannot slow the world's steps. What it does with those
it takes depends on the pacing:
- `lockstep`: the latest command of each USV acts from the step's start, or `command_delay_s` later (each step's
  commands then reach the hulls in order, some steps on and a fraction into a step);
- `realtime`: each command acts from when it arrives, on the clock that paces the run (given with it), as a boat's
  autopilot would; one that arrives after the step's time waits for the next step.

The step's messages are built from the plant by hawkeye_sim.world_messages; the run's semantics (who must answer a
step, re-sends, the end) are hawkeye_sim.run_core's.
"""

from __future__ import annotations

from collections import deque
from dataclasses import dataclass

from hawkeye_common.config import PACINGS, Params, param, require, require_positive
from hawkeye_sim.plant import Plant

TOO_MANY_COMMANDS = "more than max_commands_per_step"  # why the sim refused a cmd_vel

Switch = tuple[float, int, float, float]  # (fraction of the step, USV, v m/s, w rad/s): hawkeye_sim.plant


@dataclass(frozen=True)
class SimConfig:
    """The run's length and pacing, and what the first step waits for (the plant's parameters:
    hawkeye_sim.plant)."""

    duration_s: float = param(60.0, "simulated time after which the sim ends the run", "s")
    pacing: str = param("lockstep", "'lockstep' (deterministic, as fast as the graph can go) or 'realtime'")
    lockstep_timeout_s: float = param(2.0, "wall time after which an unanswered step is re-sent", "s")
    max_commands_per_step: int = param(4, "cmd_vel messages a USV's autopilot takes per published step (a re-sent "
                                       "step counts afresh); more are refused, so that a flood of them cannot "
                                       "slow the world's steps")
    progress_period_s: float = param(5.0, "simulated time between progress log lines", "s")
    wait_for_nodes: str = param("", "comma-separated fully qualified names of nodes that must have announced "
                                "themselves on hawkeye/node_ready, with their subscriptions in the graph, before "
                                "the first step (empty = start at once), e.g. '/evaluator,/usv_1/controller'")
    recorder: str = param("", "fully qualified name of a recorder that must subscribe to every topic the "
                          "nodes of wait_for_nodes and the sim publish before the first step (empty = none)")
    recorder_topics: tuple[str, ...] = param([], "the only topics, fully qualified, that recorder records and so "
                                             "must subscribe to (empty = every topic)")
    observer_topic: str = param("", "std_msgs/Header topic of an observer that must have taken in each step before "
                                "the one after the next (it runs one step behind, beside the loop) and the last "
                                "step before the run ends (lockstep only; empty = none), e.g. "
                                "'evaluator/step_done'")

    def __post_init__(self) -> None:
        require_positive(self, "duration_s", "lockstep_timeout_s", "progress_period_s", "max_commands_per_step")
        require(self.pacing in PACINGS, "pacing", f"must be one of {PACINGS}, got {self.pacing!r}")

    def is_last(self, t_ns: int) -> bool:
        """Whether the step at t_ns (ns) is the run's last."""
        return t_ns * 1e-9 + 1e-9 >= self.duration_s


def configure(params: Params) -> tuple[SimConfig, Plant]:
    """The run's settings and the plant, from the sim node's parameters (all it declares)."""
    return params.config(SimConfig), Plant.from_params(params)


@dataclass(frozen=True)
class Advance:
    """What one step of the world did besides moving: the commands refused as non-finite, and the USVs whose
    autopilots stopped them for want of commands (True) or follow commands again (False), (USV, stopped)."""

    refused: int
    stops: tuple[tuple[int, bool], ...]


class World:
    """The plant under the sim's settings `cfg`, stepped as the module docstring says (`command_delay_s`, >= 0:
    lockstep only). `rejected` counts the commands refused as non-finite."""

    def __init__(self, cfg: SimConfig, plant: Plant, command_delay_s: float = 0.0) -> None:
        if command_delay_s < 0.0 or (command_delay_s > 0.0 and cfg.pacing != "lockstep"):
            raise ValueError(f"a command delay of {command_delay_s} s: needs lockstep pacing and >= 0 s")
        self.cfg, self.plant = cfg, plant
        n = plant.n_usv
        self.rejected = 0
        self._taken = [0] * n  # cmd_vel taken per USV since the step was published
        self._latest: list[tuple[float, float] | None] = [None] * n  # lockstep: each USV's latest command
        self._arrived: list[tuple[int, int, float, float]] = []  # real time: (at ns, USV, v, w) not yet applied
        self._step_start_ns = 0  # real time: when the present step was published, on the clock of the arrivals
        # Lockstep with a delay: each command acts `late` steps on and a fraction `f` into that step.
        self._late, self._f = divmod(command_delay_s / plant.cfg.step_s, 1.0)
        self._on_the_way: deque[list[Switch]] = deque()

    @property
    def n_usv(self) -> int:
        return self.plant.n_usv

    @property
    def is_last(self) -> bool:
        """Whether the present step is the run's last."""
        return self.cfg.is_last(self.plant.t_ns)

    def published(self, at_ns: int) -> None:
        """The present step went out at `at_ns` (on the clock of the commands' arrivals): the commands are counted
        afresh, and the UAV's next step is integrated while the step is answered (nothing the commands change
        moves it)."""
        self._taken = [0] * self.n_usv
        self._step_start_ns = at_ns
        self.plant.prepare()

    def command(self, i: int, v: float, w: float, at_ns: int) -> str | None:
        """USV i's cmd_vel (v m/s, w rad/s) arrived at `at_ns`; None when taken, else why it was refused."""
        self._taken[i] += 1
        if self._taken[i] > self.cfg.max_commands_per_step:
            return TOO_MANY_COMMANDS
        self._latest[i] = (v, w)
        if self.cfg.pacing == "realtime":
            self._arrived.append((at_ns, i, v, w))
        return None

    def advance(self) -> Advance:
        """The plant one step on under the commands taken (module docstring)."""
        plant = self.plant
        switches = self._arrivals() if self.cfg.pacing == "realtime" else self._lockstep_commands()
        stopped = plant.stopped.copy()
        refused = plant.advance(switches)
        self.rejected += refused
        return Advance(refused, tuple((i, bool(plant.stopped[i])) for i in range(self.n_usv)
                                      if plant.stopped[i] != stopped[i]))

    def _lockstep_commands(self) -> list[Switch]:
        self._on_the_way.append([(self._f, i, *vw) for i, vw in enumerate(self._latest) if vw is not None])
        return self._on_the_way.popleft() if len(self._on_the_way) > self._late else []

    def _arrivals(self) -> list[Switch]:
        """The commands that arrived within the present step's time, each from its arrival on; later ones wait
        for the next step."""
        step_ns, begins = self.plant.cfg.step_ns, self._step_start_ns
        now = [a for a in self._arrived if a[0] < begins + step_ns]
        self._arrived = [a for a in self._arrived if a[0] >= begins + step_ns]
        return [((at - begins) / step_ns, i, v, w) for at, i, v, w in now]

    def run_values(self, wall_s: float, stale: int, resent: int) -> dict[str, object]:
        """The values of the sim's end-of-run report (hawkeye_common.diagnostics.RUN_COMPLETE), `wall_s` (s) the
        wall time the run took."""
        plant = self.plant
        return {"steps": plant.k, "sim_time_s": plant.t_ns * 1e-9, "stale_commands": stale, "resent_steps": resent,
                "rejected_commands": self.rejected, "pacing": self.cfg.pacing, "wall_time_s": round(wall_s, 3)}
