"""Unit tests for hawkeye_planner.formation (topology checks, Laplacians, formation config)."""

from __future__ import annotations

import numpy as np
import pytest

from hawkeye_common.config import ConfigError
from hawkeye_planner.formation import (
    FormationConfig,
    TopologyError,
    in_neighbours,
    laplacian,
    paper_laplacian,
    slot_positions,
    validate_topology,
)

PAPER_A = [[0, 1, 1, 0, 0], [0, 0, 1, 1, 0], [0, 1, 0, 0, 1], [0, 1, 0, 0, 1], [0, 0, 1, 1, 0]]


def test_paper_topology_is_valid() -> None:
    a = validate_topology(PAPER_A)
    assert a.dtype.kind == "i"
    np.testing.assert_array_equal(a, np.array(PAPER_A))


def test_paper_laplacian_matches_the_printed_matrix() -> None:
    printed = [[2, -1, -1, 0, 0], [0, 2, -1, -1, 0], [0, -1, 2, 0, -1], [0, -1, 0, 2, -1], [0, 0, -1, -1, 2]]
    np.testing.assert_array_equal(paper_laplacian(PAPER_A), printed)


def test_laplacian_is_in_degree_convention() -> None:
    a = np.array(PAPER_A)
    rng = np.random.default_rng(0)
    x = rng.normal(size=5)
    # Independent definition: (L x)_j = sum_i a_ij (x_j - x_i), i.e. receiver j compares itself with its senders.
    expected = np.array([sum(a[i, j] * (x[j] - x[i]) for i in range(5)) for j in range(5)])
    lap = laplacian(a)
    np.testing.assert_allclose(lap @ x, expected, rtol=1e-12, atol=1e-12)
    np.testing.assert_array_equal(lap.sum(axis=1), np.zeros(5))
    # The leader hears nobody, so its row is zero.
    np.testing.assert_array_equal(lap[0], np.zeros(5))
    np.testing.assert_array_equal(np.diag(lap), [0, 3, 3, 2, 2])


def test_in_neighbours_of_paper_topology() -> None:
    assert in_neighbours(PAPER_A, 0) == []
    assert in_neighbours(PAPER_A, 1) == [0, 2, 3]
    assert in_neighbours(PAPER_A, 2) == [0, 1, 4]
    assert in_neighbours(PAPER_A, 3) == [1, 4]
    assert in_neighbours(PAPER_A, 4) == [2, 3]
    with pytest.raises(IndexError, match="out of range"):
        in_neighbours(PAPER_A, 5)


@pytest.mark.parametrize(
    ("adjacency", "pattern"),
    [
        ([[0, 1, 0], [0, 0, 1]], "square"),
        (np.zeros((2, 2, 2)), "square"),
        ([[0]], "at least one USV"),
        ([[0, 2], [0, 0]], r"0 or 1.*\(0,1\)"),
        ([[0, np.nan], [0, 0]], "0 or 1"),
        ([[0, 1], [0, 1]], r"diagonal.*\[1\]"),
        ([[0, 1], [1, 0]], r"no in-neighbours.*\[1\]"),
    ],
)
def test_malformed_topologies_are_refused(adjacency: object, pattern: str) -> None:
    with pytest.raises(TopologyError, match=pattern):
        validate_topology(adjacency)


def test_unreachable_usvs_are_named() -> None:
    a = np.zeros((5, 5), dtype=int)
    a[0, 1] = a[1, 2] = 1
    a[3, 4] = a[4, 3] = 1  # USVs 3 and 4 talk to each other but nobody reaches them
    with pytest.raises(TopologyError, match=r"spanning tree.*\[3, 4\]"):
        validate_topology(a)


def test_formation_config_defaults_are_the_paper_scenario() -> None:
    cfg = FormationConfig()
    assert cfg.n_usv == 4
    np.testing.assert_array_equal(cfg.slots, [[-5, -5], [-10, 10], [-10, -10], [-5, 5]])
    np.testing.assert_array_equal(cfg.adjacency_matrix, PAPER_A)
    # Isosceles right triangle with the right angle at the leader: legs of 10 sqrt(2) m, perpendicular.
    leg_a, leg_b = cfg.slots[1], cfg.slots[2]
    np.testing.assert_allclose([np.linalg.norm(leg_a), np.linalg.norm(leg_b)], [np.sqrt(200.0)] * 2)
    assert leg_a @ leg_b == 0.0


def test_formation_config_accepts_lists_and_stays_hashable() -> None:
    cfg = FormationConfig(slots_m=[1, 2], adjacency=[0, 1, 0, 0])
    assert isinstance(cfg.slots_m, tuple) and isinstance(cfg.adjacency, tuple)
    hash(cfg)
    assert cfg.n_usv == 1
    np.testing.assert_array_equal(cfg.adjacency_matrix, [[0, 1], [0, 0]])


@pytest.mark.parametrize(
    ("kwargs", "key", "pattern"),
    [
        ({"slots_m": [1.0, 2.0, 3.0]}, "slots_m", "even"),
        ({"slots_m": [], "adjacency": [0]}, "slots_m", "at least one"),
        ({"slots_m": [1.0, float("inf")], "adjacency": [0, 1, 0, 0]}, "slots_m", "finite"),
        ({"slots_m": [1.0, 2.0], "adjacency": [0, 1, 0]}, "adjacency", r"\(N\+1\)\^2 = 4"),
        ({"slots_m": [1.0, 2.0, 1.0, 2.0], "adjacency": [0, 1, 1, 0, 0, 0, 0, 0, 0]}, "slots_m", r"\(1, 2\)"),
        ({"slots_m": [1.0, 2.0, 3.0, 4.0], "adjacency": [0, 1, 0, 0, 0, 0, 0, 0, 0]}, "adjacency", r"\[2\]"),
    ],
)
def test_formation_config_validation(kwargs: dict, key: str, pattern: str) -> None:
    with pytest.raises(ConfigError, match=pattern) as info:
        FormationConfig(**kwargs)
    assert info.value.key == key


def test_slot_positions_translate_with_the_leader() -> None:
    slots = FormationConfig().slots
    leader = np.array([3.0, -1.5])
    out = slot_positions(leader, slots)
    np.testing.assert_allclose(out, [[-2.0, -6.5], [-7.0, 8.5], [-7.0, -11.5], [-2.0, 3.5]])
    with pytest.raises(ValueError, match=r"\(2,\)"):
        slot_positions([1.0, 2.0, 3.0], slots)
