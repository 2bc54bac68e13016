"""Dead reckoning of a USV the camera does not see (hawkeye_control.prediction) against the exact unicycle."""

from __future__ import annotations


import numpy as np
import pytest

from hawkeye_common.config import ConfigError
from hawkeye_control.prediction import LossConfig, PosePredictor


def test_predicts_within_the_horizon_then_stops() -> None:
    predictor = PosePredictor(LossConfig(predict_horizon_s=1.0))
    assert predictor.pose(None, 0.05) is None  # nothing seen yet: nothing to predict from
    seen = np.array([3.0, -1.0, 0.0])
    np.testing.assert_array_equal(predictor.pose(seen, 0.05), seen)
    predictor.commanded(1.2, 0.0)
    poses = []
    for _ in range(20):  # 1.0 s unseen
        pose = predictor.pose(None, 0.05)
        poses.append(pose)
        predictor.commanded(1.2, 0.0)
    np.testing.assert_allclose(poses[-1], [3.0 + 1.2, -1.0, 0.0], atol=1e-12)
    assert predictor.pose(None, 0.05) is None  # beyond the horizon: stop
    assert predictor.pose(None, 0.05) is None
    # Seen again: the estimate, and a fresh horizon.
    np.testing.assert_array_equal(predictor.pose(seen, 0.05), seen)
    predictor.commanded(1.0, 0.0)
    np.testing.assert_allclose(predictor.pose(None, 0.05), [3.05, -1.0, 0.0])


def test_a_zero_horizon_stops_at_once() -> None:
    predictor = PosePredictor(LossConfig())
    predictor.pose(np.zeros(3), 0.05)
    predictor.commanded(1.0, 0.3)
    assert predictor.pose(None, 0.0) is None
    assert predictor.pose(None, 0.05) is None


def test_validation() -> None:
    with pytest.raises(ConfigError, match="predict_horizon_s"):
        LossConfig(predict_horizon_s=-1.0)
