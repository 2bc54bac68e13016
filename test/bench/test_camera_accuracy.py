"""The detector's accuracy under each camera effect (benchmarks/camera_render.py).

docs/experiments/camera-realism.md ("Camera realism: cost and accuracy of each effect") quotes, per effect, the
detector's position error (RMS, max) and the hull sightings it missed over the formation's view at t = 20 to 42 s
(44 frames, 176 sightings): QUOTED below. The check runs that same configuration, every effect, and holds each
error to 1.5 times its quoted figure and the misses to 1.2 times theirs (none where none were missed). These
figures depend on the renderer and the detector, not on the machine: the margin is for a change that moves them a
little, not for noise. The table's times per frame are one run's absolute times on this shared machine ("they vary
by about a third with its load") and are not checked here; the camera's and the detector's cost in the loop is in
the lockstep step of paper.yaml and harsh.yaml (test_step_time.py)."""

from __future__ import annotations

import math

import pytest

from benchmark_runs import BENCH

pytestmark = BENCH

FRAMES = 44
# camera-realism.md's table: error RMS mm, error max mm, sightings missing of 176.
QUOTED = {"paper": (0.8, 1.7, 0), "noise 2 DN": (1.2, 3.3, 0), "texture": (1.4, 4.4, 0),
          "texture+glint": (8.1, 28.4, 5), "blur 10 ms": (0.8, 2.3, 0), "occluder": (2.1, 22.1, 37),
          "harsh": (8.4, 28.0, 45)}


@pytest.mark.parametrize("name", list(QUOTED))
def test_the_detector_keeps_its_quoted_accuracy_under_each_camera_effect(name: str) -> None:
    import camera_render

    assert QUOTED.keys() == camera_render.CONFIGS.keys()
    r = camera_render.measure(name, FRAMES)
    rms_mm, max_mm, missing = QUOTED[name]
    print(f"{name}: error RMS {1e3 * r['error_rms_m']:.1f} mm, max {1e3 * r['error_max_m']:.1f} mm, missing "
          f"{r['missing']}/{r['sightings']}")
    assert r["sightings"] == 176
    assert 1e3 * r["error_rms_m"] <= 1.5 * rms_mm
    assert 1e3 * r["error_max_m"] <= 1.5 * max_mm
    assert r["missing"] <= math.floor(1.2 * missing)
