"""Reading a scenario: an ordinary ROS 2 params file whose sections are node names (`/**`, `/sim`,
`/**/controller`, ...) plus a `/bringup` section, ignored by the nodes, that says which perception runs and the
headline band."""

from __future__ import annotations

import re
from collections.abc import Callable, Iterable, Mapping
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import yaml

PERCEPTIONS = ("camera", "ideal")
BRINGUP_KEYS = ("band_m", "perception")  # what the launcher reads from `/bringup`


class ScenarioError(ValueError):
    """A scenario file cannot be read or is not a valid scenario; the message names the file."""


def _read(path: Path) -> dict:
    try:
        data = yaml.safe_load(Path(path).read_text())
    except (OSError, yaml.YAMLError) as exc:
        raise ScenarioError(f"cannot read scenario {path}: {exc}") from None
    if not isinstance(data, dict):
        raise ScenarioError(f"{path}: not a ROS 2 params file (top level must map node names to sections)")
    odd = [key for key in data if not isinstance(key, str)]
    if odd:
        raise ScenarioError(f"{path}: section {odd[0]!r}: a section's key must be a node name such as '/sim'")
    return data


def _section(path: Path, data: Mapping[str, Any], name: str) -> dict:
    sec = data.get(name, {}) or {}
    params = sec.get("ros__parameters", {}) if isinstance(sec, dict) else None
    if not isinstance(params, dict):
        raise ScenarioError(f"{path}: section '{name}' needs a 'ros__parameters' mapping")
    return params


def sections(path: Path) -> Callable[[str], dict]:
    """The `ros__parameters` of a params file's section by its key ("/**", "/sim", ...; {} if absent)."""
    data = _read(path)
    return lambda name: _section(path, data, name)


def node_parameters(path: Path, node: str) -> dict:
    """The parameters the node of section key `node` (e.g. "/sim", "/**/controller") takes from a scenario params
    file: the `/**` ones overlaid by its own."""
    section = sections(path)
    return {**section("/**"), **section(node)}


@dataclass(frozen=True)
class Scenario:
    """A scenario file read once: its path, its sections as loaded (key -> section), the launcher's `/bringup`
    settings and the shared `/**` parameters."""

    path: Path
    data: dict[str, Any]
    bringup: dict
    shared: dict

    @property
    def n_usv(self) -> int:
        return int(self.shared["n_usv"])

    @property
    def perception(self) -> str:
        return self.bringup.get("perception", "camera")

    @property
    def pacing(self) -> str:
        """The sim's pacing in the file: the run's, unless the launcher is told otherwise."""
        return str(self.parameters_of("/sim").get("pacing", "lockstep"))

    def section(self, name: str) -> dict:
        """The `ros__parameters` of the section of key `name` ({} if absent); ScenarioError if it has none."""
        return _section(self.path, self.data, name)

    def parameters_of(self, node: str) -> dict[str, Any]:
        """What node `node` (fully qualified name) takes from the file, by name (see parameters_of)."""
        return parameters_of(node, [self.data])


def read_scenario(path: Path) -> Scenario:
    """The scenario in params file `path`. ScenarioError if it is none: unreadable, no positive integer n_usv, an
    unknown /bringup key or perception."""
    data = _read(path)
    bringup, shared = _section(path, data, "/bringup"), _section(path, data, "/**")
    unknown = sorted(set(bringup) - set(BRINGUP_KEYS))
    if unknown:
        raise ScenarioError(f"{path}: section '/bringup': unknown key '{unknown[0]}' (the launcher reads "
                            f"{', '.join(BRINGUP_KEYS)})")
    perception = bringup.get("perception", "camera")
    if perception not in PERCEPTIONS:
        raise ScenarioError(f"{path}: /bringup perception must be one of {PERCEPTIONS}, got {perception!r}")
    n = shared.get("n_usv")
    if not isinstance(n, int) or n < 1:
        raise ScenarioError(f"{path}: /** n_usv must be a positive integer, got {n!r}")
    return Scenario(Path(path), data, bringup, shared)


def load_scenario(path: Path) -> tuple[dict, dict]:
    """(bringup settings, shared `/**` parameters) of a scenario params file (read_scenario)."""
    scenario = read_scenario(path)
    return scenario.bringup, scenario.shared


def matches(key: str, node: str) -> bool:
    """Whether a params file's section key names the node of fully qualified name `node`, as rcl reads the keys:
    `*` stands for one name token, `**` for any number of them ("/**", "/**/controller", "/usv_1/controller")."""
    pattern = "".join("(?:/[^/]+)*" if token == "**" else "/[^/]+" if token == "*" else "/" + re.escape(token)
                      for token in key.strip("/").split("/"))
    return re.fullmatch(pattern, node) is not None


def flattened(params: Mapping[str, Any], prefix: str = "") -> dict[str, Any]:
    """A section's parameters by their names, as rcl reads them: a nested mapping's keys joined to its own with
    dots (`qos_overrides: {/usv_1/pose: {subscription: {depth: 5}}}` is
    `qos_overrides./usv_1/pose.subscription.depth`)."""
    out: dict[str, Any] = {}
    for key, value in params.items():
        name = f"{prefix}{key}"
        if isinstance(value, Mapping):
            out.update(flattened(value, name + "."))
        else:
            out[name] = value
    return out


def parameters_of(node: str, files: Iterable[Mapping[str, Any]]) -> dict[str, Any]:
    """The parameters node `node` (fully qualified name) takes from params files (each as loaded: section key ->
    {"ros__parameters": ...}), by name (see flattened): every section whose key names it, in file order, later
    values winning."""
    params: dict[str, Any] = {}
    for data in files:
        for key, section in data.items():
            if matches(key, node) and isinstance(section, dict):
                params.update(flattened(section.get("ros__parameters") or {}))
    return params


def read_params_file(path: Path) -> dict[str, Any]:
    """A params file as loaded (section key -> section)."""
    return _read(path)
