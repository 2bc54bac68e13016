"""Seeded delays and losses of the messages between a run's nodes, for the in-process mode (hawkeye_tools.in_process):
the real-time failure modes of a loaded machine or a lossy radio, reproduced to the bit without either.

A delay spec is `TOPICS=MS` or `TOPICS=MS~JITTER_MS`: every message on a topic that TOPICS matches (fnmatch, on
the fully qualified name: `/usv_*/pose`) reaches each node that takes it MS milliseconds after it was published,
plus or minus up to JITTER_MS (uniform), so that a message may overtake the one before it as over a best-effort
link. `TOPICS>NODES` limits it to the nodes NODES matches (fully qualified names): `/usv_*/pose>/usv_*/controller`
is the UAV-boat radio's share of the pose reports, which the planner on the UAV takes without it. A loss spec is
`TOPICS[>NODES]=PERCENT`: each message is lost on its way to each such node with that probability. Where several
specs match a link, the first one given counts. The draws of each (topic, node) pair come from their own stream,
seeded by the seed and the pair's names: the same specs and seed give the same run. The sim takes the commands
(`/usv_*/cmd_vel`) and their acks as the node `/sim`.
"""

from __future__ import annotations

import fnmatch
import zlib
from dataclasses import dataclass, field

import numpy as np

MAX_DELAY_S = 1.0  # a delay and its jitter together, at most (20 steps of the paper's)
MAX_LOSS = 0.9
# The UAV-boat radio: what the UAV's planner and detector send each boat's controller.
RADIO = ("/usv_*/pose>/usv_*/controller", "/usv_*/reference>/usv_*/controller")


@dataclass(frozen=True)
class Where:
    """The links a spec applies to: topics and receiving nodes (fnmatch patterns of fully qualified names)."""

    topics: str
    nodes: str = "*"

    def matches(self, topic: str, node: str) -> bool:
        return fnmatch.fnmatchcase(topic, self.topics) and fnmatch.fnmatchcase(node, self.nodes)

    def __str__(self) -> str:
        return self.topics if self.nodes == "*" else f"{self.topics}>{self.nodes}"


@dataclass(frozen=True)
class Delay:
    where: Where
    delay_s: float
    jitter_s: float = 0.0


@dataclass(frozen=True)
class Loss:
    where: Where
    probability: float


def _where_value(spec: str, what: str) -> tuple[Where, str]:
    target, sep, value = spec.partition("=")
    topics, arrow, nodes = target.partition(">")
    topics, nodes = topics.strip(), nodes.strip()
    if not sep or not topics or not value.strip() or (arrow and not nodes):
        raise ValueError(f"{what} {spec!r}: expected TOPICS[>NODES]=VALUE, such as '/usv_*/pose>/usv_*/controller=50'")
    for pattern in (topics, nodes) if arrow else (topics,):
        if not pattern.startswith(("/", "*")):
            raise ValueError(f"{what} {spec!r}: {pattern!r} must match fully qualified names, which begin with '/'")
    return Where(topics, nodes if arrow else "*"), value.strip()


def parse_delay(spec: str) -> Delay:
    """A delay spec (module docstring); ValueError naming what is wrong."""
    where, value = _where_value(spec, "delay")
    mean, _, jitter = value.partition("~")
    try:
        delay_s, jitter_s = float(mean) * 1e-3, float(jitter or 0.0) * 1e-3
    except ValueError:
        raise ValueError(f"delay {spec!r}: MS and JITTER_MS must be numbers of milliseconds") from None
    if not (0.0 <= delay_s and 0.0 <= jitter_s <= delay_s and delay_s + jitter_s <= MAX_DELAY_S):
        raise ValueError(f"delay {spec!r}: needs 0 <= JITTER_MS <= MS and MS + JITTER_MS <= "
                         f"{MAX_DELAY_S * 1e3:g}")
    return Delay(where, delay_s, jitter_s)


def parse_loss(spec: str) -> Loss:
    """A loss spec (module docstring); ValueError naming what is wrong."""
    where, value = _where_value(spec, "loss")
    try:
        probability = float(value) * 1e-2
    except ValueError:
        raise ValueError(f"loss {spec!r}: PERCENT must be a number") from None
    if not 0.0 <= probability <= MAX_LOSS:
        raise ValueError(f"loss {spec!r}: PERCENT must be within 0 and {MAX_LOSS * 100:g}")
    return Loss(where, probability)


@dataclass(frozen=True)
class Links:
    """The delays and losses of a run (module docstring)."""

    delays: tuple[Delay, ...] = ()
    losses: tuple[Loss, ...] = ()
    seed: int = 0

    @classmethod
    def parse(cls, delays: list[str], losses: list[str], seed: int = 0) -> Links:
        return cls(tuple(parse_delay(d) for d in delays), tuple(parse_loss(spec) for spec in losses), seed)

    @classmethod
    def radio(cls, delay_ms: float, jitter_ms: float, loss_percent: float, seed: int = 0) -> Links:
        """The UAV-boat radio (RADIO): every pose report and reference delay_ms +/- jitter_ms late on its way to its
        controller, and lost with probability loss_percent."""
        return cls.parse([f"{where}={delay_ms:g}~{jitter_ms:g}" for where in RADIO],
                         [f"{where}={loss_percent:g}" for where in RADIO], seed)

    def describe(self) -> dict:
        """The specs, for the run's summary."""
        return {"delays_ms": {str(d.where): [round(d.delay_s * 1e3, 3), round(d.jitter_s * 1e3, 3)]
                              for d in self.delays},
                "losses_percent": {str(x.where): round(x.probability * 100, 3) for x in self.losses},
                "seed": self.seed}

    def link(self, topic: str, receiver: str) -> Link:
        """How the messages of `topic` (fully qualified) reach `receiver` (a node's fully qualified name)."""
        delay = next((d for d in self.delays if d.where.matches(topic, receiver)), None)
        loss = next((x for x in self.losses if x.where.matches(topic, receiver)), None)
        rng = np.random.default_rng([self.seed, zlib.crc32(topic.encode()), zlib.crc32(receiver.encode())])
        return Link(0.0 if delay is None else delay.delay_s, 0.0 if delay is None else delay.jitter_s,
                    0.0 if loss is None else loss.probability, rng)


@dataclass
class Link:
    """One (topic, receiver) pair's delay (s), jitter (s) and loss (probability), with its own random stream."""

    delay_s: float
    jitter_s: float
    loss: float
    rng: np.random.Generator = field(repr=False)

    @property
    def lossless_and_prompt(self) -> bool:
        return self.delay_s == 0.0 and self.loss == 0.0

    def delivery_ns(self) -> int | None:
        """The next message's time on its way (ns), None when it is lost."""
        if self.lossless_and_prompt:
            return 0
        if self.loss > 0.0 and self.rng.random() < self.loss:
            return None
        jitter = self.jitter_s * (2.0 * self.rng.random() - 1.0) if self.jitter_s > 0.0 else 0.0
        return round((self.delay_s + jitter) * 1e9)
