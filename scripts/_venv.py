"""Create and fill the project's virtual environment on first use (standard library only).

The ROS 2 wheels must run from a venv (their bootstrap hook re-executes the interpreter with the
library path set), so both quick-start scripts re-exec themselves inside `.venv`.
"""

from __future__ import annotations

import hashlib
import os
import subprocess
import sys
import venv
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
VENV = ROOT / ".venv"
STAMP = VENV / ".hawkeye-installed"


def _python() -> Path:
    return VENV / "bin" / "python"


def _wanted_stamp() -> str:
    return hashlib.sha256((ROOT / "pyproject.toml").read_bytes()).hexdigest()


def ensure_venv() -> Path:
    """Return the venv's interpreter, creating the venv and installing the project if needed."""
    if STAMP.exists() and STAMP.read_text().strip() == _wanted_stamp() and _python().exists():
        return _python()
    if not _python().exists():
        print(f"[hawkeye] creating virtual environment in {VENV} (first run only)", flush=True)
        venv.EnvBuilder(with_pip=True).create(VENV)
    print("[hawkeye] installing the project and its pinned ROS 2 Jazzy wheels into .venv ...", flush=True)
    cmd = [str(_python()), "-m", "pip", "install", "--disable-pip-version-check", "-q", "-e", f"{ROOT}[test]"]
    result = subprocess.run(cmd)
    if result.returncode != 0:
        sys.exit(f"[hawkeye] installation failed (exit {result.returncode}): {' '.join(cmd)}")
    STAMP.write_text(_wanted_stamp())
    print("[hawkeye] environment ready", flush=True)
    return _python()


def set_ros_env() -> None:
    """Keep DDS discovery on loopback unless the user chose a range."""
    os.environ.setdefault("ROS_AUTOMATIC_DISCOVERY_RANGE", "LOCALHOST")


def exec_in_venv(args: list[str]) -> None:
    """Replace this process with `.venv/bin/python ARGS`."""
    python = ensure_venv()
    set_ros_env()
    os.execv(str(python), [str(python), *args])
