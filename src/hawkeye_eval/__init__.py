"""How a run is judged (design.md "How results are judged"): metrics, the live evaluator node, the analysis of a
recorded bag and the controller comparison."""
