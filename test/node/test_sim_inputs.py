"""The sim's own subscriptions against what a stranger on the domain may send: commands, acks, observer reports and
announcements, malformed, extreme or wrongly stamped. The sim's handlers are called as its subscriptions call them;
whatever comes, the sim neither fails nor takes a step it should not, and the real answers step the world as if the
stranger had sent nothing."""

from __future__ import annotations

import math

import numpy as np
from diagnostic_msgs.msg import DiagnosticStatus, KeyValue
from geometry_msgs.msg import Twist, TwistStamped
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st
from rclpy.parameter import Parameter
from std_msgs.msg import Header

from hawkeye_common import conversions as cv
from hawkeye_common.readiness import PUB, PUB_MATCHED, SUB, SUB_MATCHED
from hawkeye_sim.run_core import AHEAD_OF_STEP, REJOIN_WAIT_S
from hawkeye_sim.sim_node import SimNode

STEP_NS = 50_000_000
FUZZ = settings(max_examples=40, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture])
values = st.one_of(st.floats(allow_nan=True, allow_infinity=True), st.sampled_from([1e300, -1e300, 0.0, 1.5]))
stamps = st.integers(-2**31 * 10**9, 2**31 * 10**9)


def _twist(v: float, w: float) -> Twist:
    tw = Twist()
    tw.linear.x, tw.angular.z = v, w
    return tw


def _stamped(header_ns: int, tw: Twist) -> TwistStamped:
    ack = TwistStamped()
    ack.header.stamp, ack.twist = cv.to_stamp(header_ns), tw
    return ack


@st.composite
def stranger(draw: st.DrawFn) -> tuple[str, int, object]:
    """One message on one of the sim's subscriptions: (handler, USV index, message)."""
    kind = draw(st.sampled_from(["cmd", "ack", "observer", "ready"]))
    i = draw(st.integers(0, 1))
    if kind == "cmd":
        return kind, i, _twist(draw(values), draw(values))
    if kind == "ack":
        return kind, i, _stamped(draw(stamps), _twist(draw(values), draw(values)))
    if kind == "observer":  # ahead of the step in hand: an honest observer never is
        header = Header()
        header.stamp = cv.to_stamp(draw(st.integers(STEP_NS + 1, 2**31 * 10**9)))
        return kind, i, header
    keys = st.sampled_from([PUB, SUB, PUB_MATCHED, SUB_MATCHED, ""]).flatmap(
        lambda prefix: st.text(max_size=12).map(lambda t: prefix + t))
    status = DiagnosticStatus(name=draw(st.sampled_from(["/sim", "/planner", "", "/x" * 40])),
                              values=[KeyValue(key=k, value=v) for k, v in
                                      draw(st.lists(st.tuples(keys, st.text(max_size=8)), max_size=6))])
    return kind, i, status


def _sim(ctx) -> SimNode:
    return SimNode(context=ctx, parameter_overrides=[
        Parameter("duration_s", value=0.5), Parameter("lockstep_timeout_s", value=600.0),
        Parameter("observer_topic", value="evaluator/step_done"), Parameter("max_commands_per_step", value=4),
        Parameter("usv_initial_poses", value=[0.0, 0.0, 0.0, 0.0, 5.0, math.pi / 2])])


def _answer(sim: SimNode, v: float) -> None:
    for i in range(2):
        sim._on_cmd(i, _twist(v, 0.1))
        sim._on_ack(i, _stamped(sim.plant.t_ns, _twist(v, 0.1)))


def _observe(sim: SimNode, stamp_ns: int) -> None:
    header = Header()
    header.stamp = cv.to_stamp(stamp_ns)
    sim._on_observer(header)


@FUZZ
@given(messages=st.lists(stranger(), max_size=12))
def test_what_a_stranger_sends_the_sim_fails_nothing_and_moves_no_step(ros_context, messages) -> None:
    # At most max_commands_per_step - 1 stray commands a USV: one more would take the real answer's place.
    cmds = [sum(1 for kind, i, _m in messages if kind == "cmd" and i == j) for j in range(2)]
    messages = [m for m in messages if m[0] != "cmd" or cmds[m[1]] < 4]
    clean, fuzzed = _sim(ros_context), _sim(ros_context)
    try:
        for sim in (clean, fuzzed):
            sim._start_when_ready()
            _answer(sim, 1.0)  # step 0: no observer needed yet
            assert sim.plant.k == 1
        handlers = {"cmd": fuzzed._on_cmd, "ack": fuzzed._on_ack, "observer": lambda _i, m: fuzzed._on_observer(m),
                    "ready": lambda _i, m: fuzzed._on_ready(m)}
        for kind, i, msg in messages:
            handlers[kind](i, msg)
        assert fuzzed.plant.k == 1  # nothing a stranger sent answers the step or stands in for the observer
        for sim in (clean, fuzzed):
            _answer(sim, 1.2)
            assert sim.plant.k == 1  # the observer has not taken step 0 yet
            _observe(sim, 0)
            assert sim.plant.k == 2
        np.testing.assert_array_equal(fuzzed.plant.usv, clean.plant.usv)
        ahead = sum(1 for kind, _i, msg in messages
                    if kind == "observer" or (kind == "ack" and cv.to_ns(msg.header.stamp) > STEP_NS))
        assert sum(n for (_topic, reason), n in fuzzed.refused.items() if reason == AHEAD_OF_STEP) == ahead
    finally:
        clean.destroy_node()
        fuzzed.destroy_node()


def test_a_step_a_restarted_node_rejoins_at_waits_until_the_observer_has_taken_it_too(ros_context) -> None:
    """The observer may match the new node's publisher after the sim has: had the sim gone on once the observer
    had the step before, the observer would miss the node's answer, never report the step, and hold back the next
    one for good."""
    sim = SimNode(context=ros_context, parameter_overrides=[
        Parameter("duration_s", value=0.5), Parameter("lockstep_timeout_s", value=600.0),
        Parameter("observer_topic", value="evaluator/step_done"), Parameter("wait_for_nodes", value="/usv_2/ctl"),
        Parameter("usv_initial_poses", value=[0.0, 0.0, 0.0, 0.0, 5.0, math.pi / 2])])
    announcement = DiagnosticStatus(name="/usv_2/ctl", values=[  # its one publisher matched by the sim
        KeyValue(key=PUB + "/usv_2/cmd_vel", value="geometry_msgs/msg/Twist"),
        KeyValue(key=PUB_MATCHED + "/usv_2/cmd_vel", value="1")])
    try:
        sim._on_ready(announcement)
        sim._start_when_ready()
        _answer(sim, 1.0)
        _answer(sim, 1.0)
        _observe(sim, 0)
        assert sim.plant.k == 2 and sim.core.resends == 0
        sim.core.sent_ns -= 2 * round(REJOIN_WAIT_S * 1e9)  # step 2 has waited: the node died and came back
        sim._on_ready(announcement)
        assert sim.core.resends == 1  # re-sent at once
        _answer(sim, 1.0)
        _observe(sim, STEP_NS)
        assert sim.plant.k == 2  # answered, but not yet observed
        _observe(sim, 2 * STEP_NS)
        assert sim.plant.k == 3
        _answer(sim, 1.0)
        assert sim.plant.k == 4  # past the rejoin, the observer works beside the loop again
    finally:
        sim.destroy_node()
