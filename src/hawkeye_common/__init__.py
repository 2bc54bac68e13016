"""What the stage packages share: the contracts between them (flight plan, camera model, hull appearance and scene,
USV limits and control point, kinematics, constants, the data the stages exchange and its messages, topic names),
configuration (frozen dataclasses, ROS parameters, the scenario reader) and the plumbing every node uses (stages and
their node, the lockstep join, readiness, diagnostics, node main, DDS settings)."""
