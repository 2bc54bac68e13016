"""The packages' import contracts (pyproject.toml, [tool.importlinter]): each stage package imports only
hawkeye_common and itself, so that a boat's computer installs its controller without the simulator; the world's step
and the run core import no rclpy; the tools import nothing of the sim's, the evaluator's and the stages' node
modules."""

from __future__ import annotations

import subprocess
import sys
import tomllib
from pathlib import Path

from importlinter.cli import lint_imports

ROOT = Path(__file__).resolve().parents[2]
PURE = ["hawkeye_sim.world", "hawkeye_sim.run_core", "hawkeye_sim.plant"]


def test_the_import_contracts_hold(capsys) -> None:
    code = lint_imports(config_filename=str(ROOT / "pyproject.toml"), no_cache=True, no_logo=True)
    assert code == 0, capsys.readouterr().out


def _forbidden(source: str) -> set[str]:
    """What the contracts forbid `source` (a module) to import."""
    contracts = tomllib.loads((ROOT / "pyproject.toml").read_text())["tool"]["importlinter"]["contracts"]
    return {module for c in contracts if c["type"] == "forbidden" and source in c["source_modules"]
            for module in c["forbidden_modules"]}


def test_the_contracts_keep_the_run_core_pure_and_the_tools_off_the_node_modules() -> None:
    assert all("rclpy" in _forbidden(module) for module in PURE)
    assert {"hawkeye_sim.sim_node", "hawkeye_eval.evaluator_node",
            "hawkeye_common.stage_node"} <= _forbidden("hawkeye_tools")


def test_the_world_step_and_the_run_core_load_no_rclpy() -> None:
    """What the contracts cannot see: an import made at run time, by a message package or importlib."""
    code = f"import sys; import {', '.join(PURE)}; print(sorted(m for m in sys.modules if m.split('.')[0] == 'rclpy'))"
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True).stdout
    assert out.strip() == "[]"
