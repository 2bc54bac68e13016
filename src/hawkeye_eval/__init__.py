"""How a run is judged (docs/design.md, "How results are judged"): metrics, the live evaluator node, the analysis
of a recorded bag and the controller comparison."""
