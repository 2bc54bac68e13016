"""The packages' import contracts (pyproject.toml, [tool.importlinter]): each stage package imports only
hawkeye_common and itself, so that a boat's computer installs its controller without the simulator."""

from __future__ import annotations

from pathlib import Path

from importlinter.cli import lint_imports

ROOT = Path(__file__).resolve().parents[2]


def test_the_import_contracts_hold(capsys) -> None:
    code = lint_imports(config_filename=str(ROOT / "pyproject.toml"), no_cache=True, no_logo=True)
    assert code == 0, capsys.readouterr().out
