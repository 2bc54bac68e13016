"""Eight hulls under one camera: the camera pipeline (hawkeye_sim.camera_sim) draws the eight default hulls and the
colour detector tells them apart: each is found where it is, or reported missing, never as another; two hulls
passing close keep their identities; a hull partly covered by another is reported missing, not misplaced."""

from __future__ import annotations

import math

import numpy as np
import pytest

from hawkeye_common.appearance import DEFAULT_HULL_COLOURS, DEFAULT_SEA_RGB, default_hulls
from hawkeye_common.scene import CameraConfig
from hawkeye_perception.detector import ColourDetector, DetectorConfig
from hawkeye_sim.camera_sim import CameraSimulator, RenderConfig
from hawkeye_sim.sea import RandomSea, SeaConfig

pytestmark = pytest.mark.slow  # about 40 s of rendering

CAMERA = CameraConfig()
HULLS = default_hulls(len(DEFAULT_HULL_COLOURS))
N = len(HULLS)
UAV = np.array([2.0, -1.0, 30.0])
LEVEL = CAMERA.rotation((0.0, 0.0, 0.0))
# Two units of sensor noise, as on a real camera: it joins sea pixels between close hulls to either.
NOISY = RenderConfig(n_usv=N, noise_std_dn=2.0)
# Where the hulls not under test wait: a ring 22 m round the UAV, well apart from each other and the pair.
PARKED = np.column_stack((UAV[0] + 22.0 * np.cos(np.arange(N) * 2.0 * math.pi / N),
                          UAV[1] + 22.0 * np.sin(np.arange(N) * 2.0 * math.pi / N), np.arange(N) * 0.7))
# The pairs of default colours nearest to being taken for each other (the smallest margins of
# hawkeye_perception.colours.colour_margins: rose and red, rose and magenta, spring green and green, spring
# green and cyan), and two of the paper's four.
CLOSE_PAIRS = [(0, 7), (3, 7), (1, 6), (4, 6), (0, 1), (2, 3)]
Frame = list[float | None]


def detector(config: DetectorConfig | None = None) -> ColourDetector:
    return ColourDetector(CAMERA.intrinsics, HULLS, DEFAULT_SEA_RGB, config)


def camera(render: RenderConfig = NOISY) -> CameraSimulator:
    return CameraSimulator(render, CAMERA, HULLS, DEFAULT_SEA_RGB, RandomSea(SeaConfig()))


def watch(cam: CameraSimulator, det: ColourDetector, frames: list[np.ndarray]) -> list[Frame]:
    """Each hull's position error (m) in each frame of the states (N, 3) `frames`, 0.1 s apart, None where the
    detector reports it missing: a hull reported at another's place shows the distance between the two."""
    out = []
    for k, states in enumerate(frames):
        stamp = int(round((10.0 + 0.1 * k) * 1e9))
        found = det.detect(cam.frame(stamp, UAV, (0.0, 0.0, 0.0), states), UAV, LEVEL)
        assert [d.index for d in found if d is not None] == [i for i, d in enumerate(found) if d is not None]
        out.append([None if d is None else math.hypot(d.x - s[0], d.y - s[1]) for d, s in zip(found, states)])
    return out


def pair_frames(a: int, b: int, path_a: np.ndarray, path_b: np.ndarray) -> list[np.ndarray]:
    """States of every hull per frame: hulls a and b along their paths (K, 3), the others parked."""
    frames = []
    for pose_a, pose_b in zip(path_a, path_b):
        states = PARKED.copy()
        states[a], states[b] = pose_a, pose_b
        frames.append(states)
    return frames


def straight(start: tuple[float, float], yaw: float, steps: int, step_m: float = 0.15) -> np.ndarray:
    """Poses (steps, 3) along a straight line from `start` (relative to the UAV) at heading `yaw`."""
    s = np.arange(steps) * step_m
    return np.column_stack((UAV[0] + start[0] + s * math.cos(yaw), UAV[1] + start[1] + s * math.sin(yaw),
                            np.full(steps, yaw)))


def test_eight_default_hulls_in_one_frame_are_each_found_where_they_are() -> None:
    """Eight hulls on two rows 8 m apart, headings all round, drifting for 1 s under 2 units of noise: every hull
    is found in every frame within 1 cm of its own pose (a swap would show metres)."""
    grid = np.array([[x, y] for y in (-4.0, 4.0) for x in (-12.0, -4.0, 4.0, 12.0)])
    yaw = np.arange(N) * 2.0 * math.pi / N + 0.2
    frames = [np.column_stack((UAV[:2] + grid + 0.1 * k * np.column_stack((np.cos(yaw), np.sin(yaw))), yaw))
              for k in range(10)]
    results = watch(camera(), detector(), frames)
    assert all(e is not None and e < 0.01 for frame in results for e in frame), results


def check_pass(results: list[Frame], pair: tuple[int, int], tolerance_m: float) -> int:
    """Assert that in every frame each of the pair is within tolerance_m or missing, and every other hull is
    found within 1 cm; the number of frames where either of the pair is missing."""
    for frame in results:
        for i, e in enumerate(frame):
            if i in pair:
                assert e is None or e < tolerance_m, (pair, frame)
            else:
                assert e is not None and e < 0.01, (pair, frame)
    return sum(frame[pair[0]] is None or frame[pair[1]] is None for frame in results)


@pytest.mark.parametrize("gap_m", [0.3, 1.0])
@pytest.mark.parametrize("a, b", CLOSE_PAIRS)
def test_hulls_passing_side_by_side_keep_their_identities(a: int, b: int, gap_m: float) -> None:
    """Two hulls on opposite courses pass each other with gap_m of water between their sides: each is found
    within 1 cm in every frame, so neither is ever taken for the other."""
    beam = HULLS[a].beam_m
    path_a = straight((-3.0, 0.0), 0.0, 30, 0.2)
    path_b = straight((3.0, beam + gap_m), math.pi, 30, 0.2)
    results = watch(camera(), detector(), pair_frames(a, b, path_a, path_b))
    assert check_pass(results, (a, b), 0.01) == 0


@pytest.mark.parametrize("gap_m", [0.3])
@pytest.mark.parametrize("a, b", CLOSE_PAIRS)
def test_hulls_bow_to_stern_keep_their_identities(a: int, b: int, gap_m: float) -> None:
    """Hull a follows hull b on one line, gap_m from its bow patch to b's stern, both turning slowly: a's white
    bow patch next to b's body never gives b a heading or a position of a's; each within 1 cm in every frame."""
    length = HULLS[a].length_m
    frames = []
    for k in range(20):
        yaw = 0.4 + 0.05 * k
        ahead = np.array([math.cos(yaw), math.sin(yaw)])
        centre_a = UAV[:2] + np.array([-2.0, 1.0]) + 0.15 * k * ahead
        states = PARKED.copy()
        states[a] = (*centre_a, yaw)
        states[b] = (*(centre_a + (length + gap_m) * ahead), yaw)
        frames.append(states)
    results = watch(camera(), detector(), frames)
    assert check_pass(results, (a, b), 0.01) == 0


@pytest.mark.parametrize("a, b", CLOSE_PAIRS)
def test_hulls_crossing_never_swap(a: int, b: int) -> None:
    """Two hulls cross at right angles, b passing over a (drawn on top) at the crossing: in every frame each is
    within 8 cm or reported missing (touching, the top one
    loses the pixels its edge shares with the other's body), and both are found again, each as itself, once apart."""
    path_a = straight((-4.0, 0.0), 0.0, 54)
    path_b = straight((0.0, -4.0), 0.5 * math.pi, 54)
    results = watch(camera(), detector(), pair_frames(a, b, path_a, path_b))
    missed = check_pass(results, (a, b), 0.08)
    assert 0 < missed < len(results) // 2  # missing only while they overlap
    assert all(e is not None for frame in results[-10:] for e in frame)


@pytest.mark.parametrize("a, b", CLOSE_PAIRS + [(7, 0), (7, 3), (6, 1), (6, 4)])
def test_a_hull_partly_covered_by_another_is_reported_missing(a: int, b: int) -> None:
    """Hull b slides over hull a, side on and end on, from touching to a third of a's area covered: the hull drawn
    below (the earlier one) is reported missing once a tenth of it is hidden and is never misplaced by 8 cm; the
    one on top, whole, is found within 8 cm or missing (its edge on the other's body is not on its sea edge)."""
    under, top = min(a, b), max(a, b)
    hull = HULLS[a]
    yaw = 0.3
    ahead, side = np.array([math.cos(yaw), math.sin(yaw)]), np.array([-math.sin(yaw), math.cos(yaw)])
    for span, direction in ((hull.beam_m, side), (hull.length_m, ahead)):
        covered = np.linspace(0.0, 0.33, 12)  # share of a's area under b
        frames = []
        for share in covered:
            states = PARKED.copy()
            states[a] = (UAV[0] + 3.0, UAV[1] - 2.0, yaw)
            states[b] = (*(states[a, :2] + (1.0 - share) * span * direction), yaw)
            frames.append(states)
        results = watch(camera(), detector(), frames)
        for frame, share in zip(results, covered):
            assert frame[under] is None or frame[under] < 0.08, (a, b, span, share, frame)
            assert frame[top] is None or frame[top] < 0.08, (a, b, span, share, frame)
            if share >= 0.1:
                assert frame[under] is None, (a, b, span, share, frame)
