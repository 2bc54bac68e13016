"""The nodes of a scenario's graph, for the launcher (one process each) and the in-process mode (the stages in one
process) alike."""

from __future__ import annotations

from dataclasses import dataclass

from hawkeye_common import topics


@dataclass(frozen=True)
class NodeSpec:
    """name: the node's name with its namespace, relative ("planner", "usv_1/controller"); module: what
    `python -m` runs; stage: the module's Stage class, empty for nodes that are not pipeline stages."""

    name: str
    module: str
    stage: str = ""

    @property
    def namespace(self) -> str:
        ns, _, _ = self.name.rpartition("/")
        return "/" + ns

    @property
    def node_name(self) -> str:
        return self.name.rpartition("/")[2]

    @property
    def fully_qualified_name(self) -> str:
        return "/" + self.name


# The live view (hawkeye_tools.foxglove_bridge), which the launcher starts with --foxglove: an observer the sim does
# not wait for.
FOXGLOVE = NodeSpec("foxglove", "hawkeye_tools.foxglove_bridge")


def scenario_nodes(perception: str, n_usv: int, record: bool) -> list[NodeSpec]:
    """The graph's nodes in start order: observers first (they must be subscribed before the sim's first step),
    then the sim, perception (`camera`: camera and detector; `ideal`: the ideal sensor), planner and controllers."""
    nodes = [NodeSpec("recorder", "hawkeye_tools.recorder_node")] if record else []
    nodes += [NodeSpec("evaluator", "hawkeye_eval.evaluator_node"), NodeSpec("sim", "hawkeye_sim.sim_node")]
    if perception == "camera":
        nodes += [NodeSpec("camera", "hawkeye_sim.camera_node", "CameraStage"),
                  NodeSpec("detector", "hawkeye_perception.detector_node", "DetectorStage")]
    else:
        nodes.append(NodeSpec("ideal_sensor", "hawkeye_sim.ideal_sensor_node", "IdealSensorStage"))
    nodes.append(NodeSpec("planner", "hawkeye_planner.apf_node", "PlannerStage"))
    nodes += [NodeSpec(f"{topics.usv_name(i)}/controller", "hawkeye_control.controller_node", "ControllerStage")
              for i in range(1, n_usv + 1)]
    return nodes
