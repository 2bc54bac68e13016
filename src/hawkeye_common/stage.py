"""A pipeline node's work without its ROS plumbing: the messages it takes per stamp, the messages it answers with,
and the step between them.

`hawkeye_common.stage_node.StageNode` runs a stage as a ROS node (subscriptions joined by stamp, publishers, re-sends
answered from a cache); the launcher's in-process mode (hawkeye_tools.in_process) runs every stage of a scenario in
one process without DDS. Both call the same `step`, which converts messages with hawkeye_common.conversions and calls
the stage package's pure core, so both compute the same answers.
"""

from __future__ import annotations

from collections.abc import Callable, Hashable, Mapping, Sequence
from dataclasses import dataclass, field
from typing import TYPE_CHECKING, Any, ClassVar, Protocol

from rclpy.qos import QoSProfile

from hawkeye_common.config import Params, param, require_nonnegative
from hawkeye_common.topics import STATE_QOS

if TYPE_CHECKING:
    from hawkeye_common.stage_runner import FramePolicy


@dataclass(frozen=True)
class Port:
    """A topic a stage reads or writes: its name as the node names it (relative, `~/private` or absolute), its
    message type and QoS. An input with `raw` is taken serialized (CDR bytes, as rclpy's raw subscriptions give
    it); any output may be answered with its CDR bytes instead of a message. An input's `read` turns the message
    (or its bytes) into what `step` takes, and raises ValueError (hawkeye_common.conversions.MessageError) for one
    it cannot use: that message is refused where it arrives and takes no part in any step."""

    topic: str
    msg_type: type
    qos: QoSProfile = field(default_factory=lambda: STATE_QOS)
    raw: bool = False
    read: Callable[[Any], Any] | None = None

    def take(self, msg: Any) -> Any:
        """What `step` gets of `msg`: `read(msg)`, or the message itself."""
        return msg if self.read is None else self.read(msg)


@dataclass(frozen=True)
class Answer:
    """What a stage publishes for one stamp: one message per output port, in order, and a callable that makes the
    messages of the extra ports (called only when somebody listens to them)."""

    messages: Sequence[Any]
    extras: Callable[[], Sequence[Any]] = field(default=lambda: ())


class Logger(Protocol):
    """The part of rclpy's logger a stage uses (a node's, or one without a node)."""

    def info(self, message: str, **kwargs: Any) -> Any: ...

    def warning(self, message: str, **kwargs: Any) -> Any: ...


class Stage:
    """One pipeline node's work. A subclass sets the ports in its constructor and implements `step`.
    hawkeye_common.stage_runner.StageRunner says when it is stepped.

    inputs: joined by stamp; `step` runs once per stamp that has a message on every one of them.
    latched: the latest message of each is passed to `step` with the joined ones (a stamp waits until each has
    arrived once); for inputs that do not change from frame to frame, such as camera_info.
    outputs: `step`'s answer, one message per port; re-published as they were when the stamp is re-sent.
    extras: published after the answer, once, off the lockstep's critical path (controller internals for plots).
    latest_only: a node that falls behind skips to its newest complete stamp (real-time pacing); in lockstep, with
    one step in flight, every stamp runs.
    policy: None (every stamp is stepped with all its inputs, as lockstep needs), or a
    hawkeye_common.stage_runner.FramePolicy that has stamps stepped with part of their inputs, answered without a
    step, or a safe state published (the controller's: hawkeye_control.input_loss).
    frame_age_s(stamp_ns): wall time (s) since the node's clock reached a stamp: how old that frame's data are now;
    0 where time stands still until a step is answered (in process, in lockstep). The runner sets it.
    """

    name: ClassVar[str]  # the node's name, unless remapped
    latest_only: ClassVar[bool] = False

    def __init__(self) -> None:
        self.inputs: dict[Hashable, Port] = {}
        self.latched: dict[Hashable, Port] = {}
        self.outputs: list[Port] = []
        self.extras: list[Port] = []
        self.frame_age_s: Callable[[int], float] = lambda stamp_ns: 0.0
        self.policy: FramePolicy | None = None

    def step(self, stamp_ns: int, msgs: Mapping[Hashable, Any]) -> Answer | None:
        """The answer to the inputs of `stamp_ns` (keys of `inputs` and `latched`), or None when they are rejected
        (the stage logs why): nothing is published for that stamp."""
        raise NotImplementedError


class StageFactory(Protocol):
    """A Stage subclass: built from its parameters and a logger."""

    name: ClassVar[str]

    def __call__(self, params: Params, logger: Logger) -> Stage: ...


@dataclass(frozen=True)
class InputConfig:
    """How far ahead of its clock a stage node takes what it is sent."""

    max_stamp_lead_s: float = param(0.5, "an input stamped further ahead of the node's clock is refused: on sim "
                                    "time, what a step's messages may run ahead of its /clock; on the system clock, "
                                    "how far the clocks of the hosts may disagree", "s")

    def __post_init__(self) -> None:
        require_nonnegative(self, "max_stamp_lead_s")


def build_stage(factory: StageFactory, params: Params, log: Logger) -> tuple[Stage, InputConfig]:
    """The stage and the input settings a stage node takes from `params`: every parameter it declares but the
    `qos_overrides` of its ports."""
    return factory(params, log), params.config(InputConfig)
