"""Wave texture and sun glint (hawkeye_sim.sea_surface) against the sea's slope statistics and mirror geometry."""

from __future__ import annotations

import math

import numpy as np
import pytest

from hawkeye_common.camera_model import CameraIntrinsics, camera_rotation, project
from hawkeye_sim.sensor import expose
from hawkeye_sim.sea import RandomSea, SeaConfig
from hawkeye_sim.sea_surface import SeaSurface, sun_direction

INTR = CameraIntrinsics.from_perspective_angle(512, 512, 100.0)
SEA_RGB = (28, 72, 118)
WAVES = RandomSea(SeaConfig(spectrum="jonswap", hs_m=0.5, tp_s=3.0, direction_rad=0.5, seed=1))
CALM = RandomSea(SeaConfig())


def surface(sea: RandomSea, azimuth: float = 0.3, elevation: float = 0.9, contrast: float = 1.0,
            glint: float = 0.0, roughness: float = 0.05, grid_m: float = 0.25, step_px: int = 2) -> SeaSurface:
    return SeaSurface(INTR, sea, SEA_RGB, azimuth, elevation, contrast, glint, roughness, grid_m, step_px)


def test_sun_direction() -> None:
    np.testing.assert_allclose(sun_direction(0.0, math.pi / 2), [0.0, 0.0, 1.0], atol=1e-15)
    np.testing.assert_allclose(sun_direction(math.pi / 2, 0.0), [0.0, 1.0, 0.0], atol=1e-15)
    assert np.linalg.norm(sun_direction(2.1, 0.7)) == pytest.approx(1.0)


def test_a_calm_sea_keeps_its_colour_whatever_the_sun() -> None:
    image = surface(CALM, contrast=1.0).radiance(3.0, np.array([4.0, -1.0, 30.0]), camera_rotation(0.02, -0.01))
    np.testing.assert_array_equal(image, np.broadcast_to(np.float32(SEA_RGB), image.shape))


@pytest.mark.parametrize("step_px, grid_m, rtol", [(1, 0.1, 0.05), (2, 0.25, 0.1)])
def test_texture_variance_is_the_slope_variance_along_the_sun(step_px: int, grid_m: float, rtol: float) -> None:
    """Lambert shading relative to a flat sea, 1 - (s . l_xy) / l_z to first order in the slope s: its variance
    over space and time is l^T E[s s^T] l / l_z^2, E[s s^T] = sum_k a_k^2 k k^T / 2 from the sea's components."""
    azimuth, elevation = 0.3, 0.9
    l = sun_direction(azimuth, elevation)
    k = WAVES.wavenumber[:, None] * np.column_stack((np.cos(WAVES.direction), np.sin(WAVES.direction)))
    cov = 0.5 * (WAVES.amplitude[:, None, None] ** 2 * k[:, :, None] * k[:, None, :]).sum(axis=0)
    expected = float(l[:2] @ cov @ l[:2]) / l[2] ** 2
    shader = surface(WAVES, azimuth, elevation, grid_m=grid_m, step_px=step_px)
    factors = np.array([shader.radiance(1.7 * n, np.array([5.0 * n, 0.0, 30.0]), camera_rotation())[..., 2] / 118.0
                        for n in range(8)])
    assert factors.var() == pytest.approx(expected, rel=rtol)
    assert abs(factors.mean() - 1.0) < 0.01  # about the configured colour: second order in the slope
    # The contrast scales the texture's deviation from the flat colour.
    half = surface(WAVES, azimuth, elevation, contrast=0.5, grid_m=grid_m, step_px=step_px)
    full = shader.radiance(4.0, np.array([0.0, 0.0, 30.0]), camera_rotation())
    np.testing.assert_allclose(half.radiance(4.0, np.array([0.0, 0.0, 30.0]), camera_rotation()) - SEA_RGB,
                               0.5 * (full - SEA_RGB), atol=1e-3)


def test_interpolated_slopes_follow_the_sea() -> None:
    shader = surface(WAVES, grid_m=0.1, step_px=1)
    cam = np.array([12.0, -3.0, 30.0])
    sx, sy = shader.slopes(7.0, cam, camera_rotation())
    rows, cols = np.array([10, 200, 256, 300, 501]), np.array([30, 400, 256, 77, 250])
    ground = np.column_stack((cam[0] + (cols + 0.5 - 256.0) * 30.0 / INTR.fx, cam[1] - (rows + 0.5 - 256.0) * 30.0 /
                              INTR.fx))
    truth = WAVES.slope(7.0, ground)
    # Bilinear on a 0.1 m grid: within 1e-3 of slopes of rms 0.1.
    np.testing.assert_allclose(np.column_stack((sx[rows, cols], sy[rows, cols])), truth, atol=1e-3)


@pytest.mark.parametrize("azimuth, elevation", [(math.pi, 1.15), (0.4, 1.2), (-2.0, 1.35)])
def test_glint_on_a_calm_sea_is_at_the_mirror_point(azimuth: float, elevation: float) -> None:
    """A flat mirror reflects the sun into the camera at P with P - C parallel to (l_x, l_y, -l_z): the water point
    C_xy + C_z (l_x, l_y) / l_z, on the sun's side."""
    cam = np.array([3.0, -2.0, 30.0])
    shader = surface(CALM, azimuth, elevation, contrast=0.0, glint=500.0, step_px=1)
    glint = shader.radiance(0.0, cam, camera_rotation())[..., 0] - SEA_RGB[0]
    l = sun_direction(azimuth, elevation)
    mirror = np.array([[cam[0] + cam[2] * l[0] / l[2], cam[1] + cam[2] * l[1] / l[2], 0.0]])
    expected, _ = project(mirror, cam, camera_rotation(), INTR)
    row, col = np.unravel_index(np.argmax(glint), glint.shape)
    assert np.hypot(col + 0.5 - expected[0, 0], row + 0.5 - expected[0, 1]) <= 1.0
    assert glint.max() == pytest.approx(500.0, rel=0.01)
    # Off the mirror point the glint falls off as exp(-|slope error|^2 / (2 sigma^2)): far away it is gone.
    assert glint[0, 0] < 1e-3 or glint[-1, -1] < 1e-3


def test_glints_on_waves_are_saturated_white_patches_where_facets_mirror_the_sun() -> None:
    shader = surface(WAVES, math.pi, 1.15, contrast=1.0, glint=1000.0)
    cam = np.array([10.0, 1.0, 30.0])
    radiance = shader.radiance(3.0, cam, camera_rotation())
    image = expose(radiance, [0.8, 0.7, 0.55], 0.0, 1, 0)  # a warm, dim light: the sensor still saturates
    saturated = np.all(image == 255, axis=2)
    assert 0.002 < saturated.mean() < 0.1  # patches, not the whole sea
    # They lie on the sun's side of nadir, scattered by the waves around the mirror point (13.4 m west).
    cols = np.nonzero(saturated)[1]
    assert np.median(cols) < 256 - 40
    # Without waves the same sun gives one patch at the mirror point; with them the patches move with the waves.
    later = expose(shader.radiance(3.5, cam, camera_rotation()), [0.8, 0.7, 0.55], 0.0, 1, 0)
    assert np.mean(saturated != np.all(later == 255, axis=2)) > 0.5 * saturated.mean()


def test_validation() -> None:
    with pytest.raises(ValueError, match="sun_elevation_rad"):
        surface(WAVES, elevation=0.0)
    with pytest.raises(ValueError, match="step_px"):
        surface(WAVES, step_px=0)
    with pytest.raises(ValueError, match="glint_roughness"):
        surface(WAVES, roughness=0.0)
    with pytest.raises(ValueError, match="horizon"):
        surface(WAVES).radiance(0.0, np.array([0.0, 0.0, 30.0]), camera_rotation(pitch=1.2))
