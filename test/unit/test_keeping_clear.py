"""Keeping clear over generated scenarios, closed loop in process with ideal sensing (a sample of
benchmarks/safety_sweep.py's): whatever the shape, the starts and the headings, no two hull centres come closer
than 2.0 m, and no boats lock each other out of their slots: the formation converges within 1.6 times its physical
bound. (How close to the bound it converges is the benchmark's figure.) Over a radio that delays and loses the
controllers' inputs, in virtual real time, the hulls keep apart as well."""

from __future__ import annotations

import math
from pathlib import Path

import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from hawkeye_tools.bringup.plan import paced_in_process
from hawkeye_tools.in_process import run_in_process
from hawkeye_tools.links import Links
from hawkeye_tools.scenario_generator import HOLD_S, SHAPES, generate, write

pytestmark = pytest.mark.slow

MIN_SEPARATION_M = 2.0
MAX_BOUND_RATIO = 1.6


@settings(max_examples=6, deadline=None, derandomize=True, suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(seed=st.integers(1000, 10**6), n=st.sampled_from([4, 6, 8]), shape=st.sampled_from(SHAPES))
def test_generated_scenarios_keep_their_hulls_apart(seed: int, n: int, shape: str, tmp_path: Path) -> None:
    scenario = generate(seed, n, shape)
    path = tmp_path / f"scenario_{seed}.yaml"
    write(scenario, path)
    duration = float(math.ceil(MAX_BOUND_RATIO * scenario.bound_s + HOLD_S))
    metrics = run_in_process(path, {"/sim": {"duration_s": duration}}, log_level="error").metrics
    assert metrics["min_separation_m"] >= MIN_SEPARATION_M, (seed, n, shape)
    t_c = metrics["convergence_times_s"]["0.005"]
    assert t_c is not None and t_c <= MAX_BOUND_RATIO * metrics["physical_bound_s"], (seed, n, shape, t_c)


@settings(max_examples=6, deadline=None, derandomize=True, suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(seed=st.integers(1000, 10**6), n=st.integers(4, 8), shape=st.sampled_from(SHAPES),
       delay_ms=st.sampled_from([0, 50, 100, 200]), loss_percent=st.sampled_from([0, 30, 50]))
def test_over_a_late_lossy_radio_generated_scenarios_keep_their_hulls_apart(seed: int, n: int, shape: str,
                                                                            delay_ms: int, loss_percent: int,
                                                                            tmp_path: Path) -> None:
    """Every pose report and reference delay_ms +/- a quarter late and lost with probability loss_percent on its
    way to its controller (the radio; seeded by the scenario's seed), through the approach, where the boats pass
    each other: no two hull centres ever closer than 2.0 m."""
    scenario = generate(seed, n, shape)
    path = tmp_path / f"scenario_{seed}.yaml"
    write(scenario, path)
    overrides = {"/sim": {"duration_s": float(math.ceil(1.2 * scenario.bound_s))},
                 **paced_in_process("realtime")}
    links = Links.radio(delay_ms, delay_ms / 4, loss_percent, seed)
    metrics = run_in_process(path, overrides, log_level="error", links=links).metrics
    assert metrics["min_separation_m"] >= MIN_SEPARATION_M, (seed, n, shape, delay_ms, loss_percent)
