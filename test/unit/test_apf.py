"""Unit tests for hawkeye_planner.apf (Eq. 19-25)."""

from __future__ import annotations

import numpy as np
import pytest

from hawkeye_common.config import ConfigError
from hawkeye_planner.apf import ApfConfig, apf_gradient, potential

CFG = ApfConfig()


def _fd_gradient(p: np.ndarray, t: np.ndarray, valid: np.ndarray, mask: np.ndarray | None) -> np.ndarray:
    """Central differences of J with points == hulls moved together."""
    h = 1e-6
    g = np.zeros_like(p)
    for i in range(p.shape[0]):
        for k in range(2):
            dp = np.zeros_like(p)
            dp[i, k] = h
            jp = potential(p + dp, t, p + dp, valid, CFG, mask)
            jm = potential(p - dp, t, p - dp, valid, CFG, mask)
            g[i, k] = (jp - jm) / (2 * h)
    return g


def test_gradient_matches_finite_differences_of_potential() -> None:
    rng = np.random.default_rng(1)
    for _ in range(5):
        # Clustered within ~1 m so the repulsion is active and the check is not just the linear attraction.
        p = rng.normal(scale=0.4, size=(5, 2))
        t = rng.normal(scale=3.0, size=(5, 2))
        valid = np.ones(5, dtype=bool)
        grad = apf_gradient(p, t, p, valid, CFG)
        np.testing.assert_allclose(grad, _fd_gradient(p, t, valid, None), rtol=1e-6, atol=1e-7)
        assert np.max(np.abs(grad - CFG.a * (p - t))) > 0.1  # repulsion is really in play


def test_gradient_matches_finite_differences_with_symmetric_mask_and_invalid_row() -> None:
    rng = np.random.default_rng(2)
    p = rng.normal(scale=0.4, size=(4, 2))
    t = rng.normal(size=(4, 2))
    valid = np.array([True, True, False, True])
    mask = np.ones((4, 4), dtype=bool)
    mask[0, 1] = mask[1, 0] = False
    grad = apf_gradient(p, t, p, valid, CFG, mask)
    fd = _fd_gradient(p, t, valid, mask)
    np.testing.assert_allclose(grad[valid], fd[valid], rtol=1e-6, atol=1e-7)
    assert np.all(np.isnan(grad[2]))


def test_attraction_only_when_far_apart() -> None:
    p = np.array([[0.0, 0.0], [10.0, 0.0], [0.0, 10.0]])
    t = np.array([[1.0, 2.0], [10.0, -1.0], [3.0, 10.0]])
    grad = apf_gradient(p, t, p, np.ones(3, dtype=bool), CFG)
    np.testing.assert_allclose(grad, 0.5 * (p - t), rtol=0, atol=1e-12)


def test_repulsion_vanishes_beyond_one_and_a_half_metres() -> None:
    for d in (1.5, 2.0, 5.0):
        p = np.array([[0.0, 0.0], [d, 0.0]])
        grad = apf_gradient(p, p, p, np.ones(2, dtype=bool), CFG)
        assert np.all(np.abs(grad) < 1e-5)
    # ...but acts at short range, pushing USV 0 away from USV 1 (descent direction -grad points to -x).
    d = 0.3
    p = np.array([[0.0, 0.0], [d, 0.0]])
    grad = apf_gradient(p, p, p, np.ones(2, dtype=bool), CFG)
    np.testing.assert_allclose(grad[0], [CFG.b * d * np.exp(-d * d / CFG.c), 0.0], rtol=1e-12)


def test_repulsion_obeys_newtons_third_law() -> None:
    rng = np.random.default_rng(3)
    h = rng.normal(scale=0.5, size=(6, 2))
    p = rng.normal(size=(6, 2))
    # With points == targets only the pairwise repulsion remains; internal forces sum to zero.
    grad = apf_gradient(p, p, h, np.ones(6, dtype=bool), CFG)
    np.testing.assert_allclose(grad.sum(axis=0), [0.0, 0.0], atol=1e-12)
    pair = apf_gradient(p[:2], p[:2], h[:2], np.ones(2, dtype=bool), CFG)
    np.testing.assert_allclose(pair[0], -pair[1], rtol=1e-12)


def test_points_and_hulls_play_separate_roles() -> None:
    hulls = np.array([[0.0, 0.0], [0.2, 0.0]])
    points = np.array([[1.0, 1.0], [-4.0, 2.0]])  # e.g. look-ahead control points
    targets = np.array([[0.0, 1.0], [-4.0, 0.0]])
    grad = apf_gradient(points, targets, hulls, np.ones(2, dtype=bool), CFG)
    rep = CFG.b * 0.2 * np.exp(-0.04 / CFG.c)
    np.testing.assert_allclose(grad, [[0.5 + rep, 0.0], [-rep, 1.0]], rtol=1e-12)


def test_mask_and_valid_select_repelling_neighbours() -> None:
    h = np.array([[0.0, 0.0], [0.3, 0.0], [0.0, 0.3]])
    f = CFG.b * 0.3 * np.exp(-0.09 / CFG.c)
    valid = np.ones(3, dtype=bool)
    mask = np.ones((3, 3), dtype=bool)
    mask[0, 2] = False  # USV 0 ignores USV 2; USV 2 still sees USV 0
    grad = apf_gradient(h, h, h, valid, CFG, mask)
    np.testing.assert_allclose(grad[0], [f, 0.0], rtol=1e-12)
    d20, d21 = h[2] - h[0], h[2] - h[1]
    expected_2 = -CFG.b * (d20 * np.exp(-(d20 @ d20) / CFG.c) + d21 * np.exp(-(d21 @ d21) / CFG.c))
    np.testing.assert_allclose(grad[2], expected_2, rtol=1e-12)
    # An unseen USV with a NaN estimate neither feels nor exerts force, and does not poison the others.
    h_nan = h.copy()
    h_nan[1] = np.nan
    grad = apf_gradient(h_nan, h_nan, h_nan, np.array([True, False, True]), CFG)
    assert np.all(np.isnan(grad[1]))
    np.testing.assert_allclose(grad[0], [0.0, f], rtol=1e-12)
    np.testing.assert_allclose(grad[2], [0.0, -f], rtol=1e-12)


def test_potential_of_known_configuration() -> None:
    p = np.array([[0.0, 0.0], [0.3, 0.0]])
    t = np.array([[1.0, 0.0], [0.3, 2.0]])
    expected = 0.5 * 0.5 * (1.0 + 4.0) + 0.5 * 5.0 * 0.15 * np.exp(-0.09 / 0.15)
    assert potential(p, t, p, np.ones(2, dtype=bool), CFG) == pytest.approx(expected, rel=1e-12)


def test_input_errors_are_named() -> None:
    p = np.zeros((2, 2))
    ok = np.ones(2, dtype=bool)
    with pytest.raises(ValueError, match="targets"):
        apf_gradient(p, np.zeros((3, 2)), p, ok, CFG)
    with pytest.raises(ValueError, match="valid"):
        apf_gradient(p, p, p, np.ones(2), CFG)
    with pytest.raises(ValueError, match=r"hulls rows \[0\]"):
        apf_gradient(p, p, np.array([[np.nan, 0.0], [1.0, 1.0]]), ok, CFG)
    with pytest.raises(ValueError, match="repulsion_mask"):
        apf_gradient(p, p, p, ok, CFG, np.ones((3, 3), dtype=bool))
    with pytest.raises(ValueError, match="symmetric"):
        potential(p, p, p, ok, CFG, np.array([[False, True], [False, False]]))
    with pytest.raises(ConfigError) as info:
        ApfConfig(c=0.0)
    assert info.value.key == "c"


def test_an_unseen_usv_still_repels_from_where_it_is_held() -> None:
    cfg = ApfConfig(a=0.5, b=5.0, c=0.15)
    hulls = np.array([[0.0, 0.0], [0.3, 0.0], [5.0, 5.0]])
    targets = hulls.copy()  # no attraction: only the repulsion is left
    valid = np.array([True, False, True])
    unseen = np.where(valid[:, None], hulls, np.nan)
    free = apf_gradient(unseen, targets, unseen, valid, cfg)
    np.testing.assert_allclose(free[0], 0.0, atol=1e-12)  # without a held position nothing repels USV 1
    held = np.array([[np.nan, np.nan], [0.3, 0.0], [np.nan, np.nan]])
    grad = apf_gradient(unseen, targets, unseen, valid, cfg, held=held)
    # As if USV 2 were seen at its held position, for USV 1 (USV 2 itself still feels nothing: NaN).
    seen = apf_gradient(hulls, targets, hulls, np.ones(3, bool), cfg)
    np.testing.assert_allclose(grad[0], seen[0], rtol=1e-12)
    np.testing.assert_allclose(grad[2], seen[2], rtol=1e-12, atol=1e-300)
    assert np.all(np.isnan(grad[1]))
