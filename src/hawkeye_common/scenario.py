"""Reading a scenario: an ordinary ROS 2 params file whose sections are node names (`/**`, `/sim`,
`/**/controller`, ...) plus a `/bringup` section, ignored by the nodes, that says which perception runs and the
headline band."""

from __future__ import annotations

import re
from collections.abc import Callable, Iterable, Mapping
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


def sections(path: Path) -> Callable[[str], dict]:
    """The `ros__parameters` of a params file's section by its key ("/**", "/sim", ...; {} if absent)."""
    data = _read(path)

    def section(name: str) -> dict:
        sec = data.get(name, {}) or {}
        params = sec.get("ros__parameters", {}) if isinstance(sec, dict) else None
        if not isinstance(params, dict):
            raise ScenarioError(f"{path}: section '{name}' needs a 'ros__parameters' mapping")
        return params

    return section


def node_parameters(path: Path, node: str) -> dict:
    """The parameters the node of section key `node` (e.g. "/sim", "/**/controller") takes from a scenario params
    file: the `/**` ones overlaid by its own."""
    section = sections(path)
    return {**section("/**"), **section(node)}


def load_scenario(path: Path) -> tuple[dict, dict]:
    """(bringup settings, shared `/**` parameters) of a scenario params file."""
    section = sections(path)
    bringup, shared = section("/bringup"), section("/**")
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
    return bringup, shared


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
