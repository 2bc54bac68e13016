"""Pinhole model of the UAV's downward camera and its intersection with the water plane (paper Eq. 1-5).

Frames and conventions
----------------------
* World frame ``map`` (REP-103): x east, y north, z up; the water surface is the plane z = ``plane_z`` (0 m).
* Camera frame = optical frame: x_c right in the image, y_c down in the image, z_c along the view.
  A nadir camera whose mount has roll = pitch = yaw = 0 has x_c = world +x (east), y_c = world -y (south),
  z_c = world -z (down), so "up" in the image is north.
* ``R_wc`` (3x3) rotates camera-frame vectors into the world frame: its columns are the camera axes expressed
  in world coordinates, and a world point p is seen at p_c = R_wc^T (p - cam_pos).
* Pixel coordinates are continuous: pixel (column i, row j) covers [i, i+1) x [j, j+1), so its centre is
  (i + 0.5, j + 0.5) and the centre of a 512 px image is (256, 256). u grows with the column (right), v with
  the row (down). ``cx``/``cy`` are in this convention.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

# Rays with |d_z| below this fraction of their length are treated as parallel to the plane.
_PARALLEL_EPS = 1e-9

# Camera axes in the mount/body frame for a nadir camera: x_c = x_b, y_c = -y_b, z_c = -z_b.
_R_BODY_CAMERA = np.array([[1.0, 0.0, 0.0], [0.0, -1.0, 0.0], [0.0, 0.0, -1.0]])


@dataclass(frozen=True)
class CameraIntrinsics:
    """Pinhole intrinsics: image size in px, focal lengths fx, fy in px, principal point (cx, cy) in px."""

    width_px: int
    height_px: int
    fx: float
    fy: float
    cx: float
    cy: float

    def __post_init__(self) -> None:
        for key in ("width_px", "height_px"):
            value = getattr(self, key)
            if isinstance(value, bool) or not isinstance(value, (int, np.integer)) or value <= 0:
                raise ValueError(f"CameraIntrinsics.{key} must be a positive integer, got {value!r}")
        for key in ("fx", "fy", "cx", "cy"):
            value = getattr(self, key)
            if not math.isfinite(float(value)):
                raise ValueError(f"CameraIntrinsics.{key} must be finite, got {value!r}")
        if self.fx <= 0.0 or self.fy <= 0.0:
            raise ValueError(f"CameraIntrinsics focal lengths must be > 0, got fx={self.fx!r}, fy={self.fy!r}")

    @classmethod
    def from_perspective_angle(
        cls, width_px: int, height_px: int, perspective_angle_deg: float
    ) -> CameraIntrinsics:
        """Square-pixel camera whose horizontal field of view is `perspective_angle_deg` (paper Sec. 5)."""
        if not 0.0 < perspective_angle_deg < 180.0:
            raise ValueError(f"perspective angle must be in (0, 180) deg, got {perspective_angle_deg!r}")
        f = width_px / (2.0 * math.tan(math.radians(perspective_angle_deg) / 2.0))  # 512 px, 100 deg -> 214.81
        return cls(width_px, height_px, f, f, width_px / 2.0, height_px / 2.0)

    @property
    def K(self) -> np.ndarray:
        """3x3 intrinsic matrix (Eq. 4)."""
        return np.array([[self.fx, 0.0, self.cx], [0.0, self.fy, self.cy], [0.0, 0.0, 1.0]])


def camera_rotation(roll: float = 0.0, pitch: float = 0.0, yaw: float = 0.0) -> np.ndarray:
    """R_wc of a nadir camera rigidly mounted on a body with ZYX attitude (yaw, pitch, roll) in rad (REP-103).

    With a stabilising gimbal pass only the yaw (0 in the paper); without one, the body's full attitude.
    """
    cr, sr = math.cos(roll), math.sin(roll)
    cp, sp = math.cos(pitch), math.sin(pitch)
    cy, sy = math.cos(yaw), math.sin(yaw)
    r_x = np.array([[1.0, 0.0, 0.0], [0.0, cr, -sr], [0.0, sr, cr]])
    r_y = np.array([[cp, 0.0, sp], [0.0, 1.0, 0.0], [-sp, 0.0, cp]])
    r_z = np.array([[cy, -sy, 0.0], [sy, cy, 0.0], [0.0, 0.0, 1.0]])
    return r_z @ r_y @ r_x @ _R_BODY_CAMERA


def _check_pose(cam_pos: np.ndarray, R_wc: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    cam_pos = np.asarray(cam_pos, dtype=float)
    R_wc = np.asarray(R_wc, dtype=float)
    if cam_pos.shape != (3,):
        raise ValueError(f"cam_pos must have shape (3,), got {cam_pos.shape}")
    if R_wc.shape != (3, 3):
        raise ValueError(f"R_wc must have shape (3, 3), got {R_wc.shape}")
    return cam_pos, R_wc


def project(
    points_world: np.ndarray, cam_pos: np.ndarray, R_wc: np.ndarray, intr: CameraIntrinsics
) -> tuple[np.ndarray, np.ndarray]:
    """World points (N, 3) in m -> pixels (N, 2) as (u, v) and depth z_c (N,) in m (Eq. 3-4).

    Points with depth <= 0 (behind the camera) get NaN pixels.
    """
    cam_pos, R_wc = _check_pose(cam_pos, R_wc)
    points = np.asarray(points_world, dtype=float)
    if points.ndim != 2 or points.shape[1] != 3:
        raise ValueError(f"points_world must have shape (N, 3), got {points.shape}")
    p_c = (points - cam_pos) @ R_wc  # rows are R_wc^T (p - d), Eq. 3
    depth = p_c[:, 2]
    pixels = np.full((points.shape[0], 2), np.nan)
    front = depth > 0.0
    pixels[front, 0] = intr.fx * p_c[front, 0] / depth[front] + intr.cx  # Eq. 4
    pixels[front, 1] = intr.fy * p_c[front, 1] / depth[front] + intr.cy
    return pixels, depth


def _ray_matrix(R_wc: np.ndarray, intr: CameraIntrinsics) -> np.ndarray:
    """R_wc K^-1: the world ray direction d = R_wc K^-1 [u, v, 1]^T of pixel (u, v) (Eq. 4-5 inverted)."""
    return R_wc @ np.array(
        [[1.0 / intr.fx, 0.0, -intr.cx / intr.fx], [0.0, 1.0 / intr.fy, -intr.cy / intr.fy], [0.0, 0.0, 1.0]]
    )


def ray_plane_intersection(
    pixels: np.ndarray, cam_pos: np.ndarray, R_wc: np.ndarray, intr: CameraIntrinsics, plane_z: float
) -> tuple[np.ndarray, np.ndarray]:
    """Pixel rays (N, 2) -> their points (N, 3) on z = plane_z in m and a mask (N,) of rays that meet it in front.

    Unlike pixel_to_ground this never raises; points where the mask is False are meaningless.
    """
    pixels = np.asarray(pixels, dtype=float)
    if pixels.ndim != 2 or pixels.shape[1] != 2:
        raise ValueError(f"pixels must have shape (N, 2), got {pixels.shape}")
    # Column-wise arithmetic because this runs on every renderer sub-sample.
    m = _ray_matrix(R_wc, intr)
    u, v = pixels[:, 0], pixels[:, 1]
    out = np.empty((3, pixels.shape[0])).T  # column-major: contiguous x, y, z columns
    for axis in range(3):
        col = out[:, axis]
        np.multiply(m[axis, 0], u, out=col)
        col += m[axis, 1] * v
        col += m[axis, 2]
    d_x, d_y, d_z = out[:, 0], out[:, 1], out[:, 2]
    # Grazing rays (|d_z| <= eps |d|) count as parallel: their "intersection" is numerically meaningless.
    grazing = d_z * d_z <= _PARALLEL_EPS**2 * (d_x * d_x + d_y * d_y + d_z * d_z)
    with np.errstate(divide="ignore", invalid="ignore"):
        s = (plane_z - cam_pos[2]) / d_z  # range scale at which the ray meets the plane
        valid = (s > 0.0) & ~grazing
        d_x *= s
        d_y *= s
    d_x += cam_pos[0]
    d_y += cam_pos[1]
    out[:, 2] = plane_z
    return out, valid


def corner_grid_on_plane(
    box: tuple[int, int, int, int], cam_pos: np.ndarray, R_wc: np.ndarray, intr: CameraIntrinsics, plane_z: float
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """ray_plane_intersection of the pixel corners of box (r0, r1, c0, c1), end-exclusive: the corners (u, v) with
    u in c0..c1 and v in r0..r1, as x, y (m) and the mask, each (r1 - r0 + 1, c1 - c0 + 1). The same numbers to the
    bit, from one row and one column of products instead of one per corner."""
    r0, r1, c0, c1 = box
    m = _ray_matrix(R_wc, intr)
    u = np.arange(c0, c1 + 1, dtype=np.float64)
    v = np.arange(r0, r1 + 1, dtype=np.float64)
    d_x, d_y, d_z = (np.add.outer(m[axis, 1] * v, m[axis, 0] * u) + m[axis, 2] for axis in range(3))
    grazing = d_z * d_z <= _PARALLEL_EPS**2 * (d_x * d_x + d_y * d_y + d_z * d_z)
    with np.errstate(divide="ignore", invalid="ignore"):
        s = (plane_z - cam_pos[2]) / d_z
        valid = (s > 0.0) & ~grazing
        d_x *= s
        d_y *= s
    d_x += cam_pos[0]
    d_y += cam_pos[1]
    return d_x, d_y, valid


def corner_grid_to_ground(
    box: tuple[int, int, int, int], cam_pos: np.ndarray, R_wc: np.ndarray, intr: CameraIntrinsics,
    plane_z: float = 0.0,
) -> tuple[np.ndarray, np.ndarray]:
    """corner_grid_on_plane's x, y; ValueError, as from pixel_to_ground, if a corner's ray misses the plane."""
    cam_pos, R_wc = _check_pose(cam_pos, R_wc)
    x, y, valid = corner_grid_on_plane(box, cam_pos, R_wc, intr, plane_z)
    if not np.all(valid):
        row, col = (int(k[0]) for k in np.nonzero(~valid))
        raise ValueError(f"{int(np.count_nonzero(~valid))} pixel ray(s) do not meet the plane z={plane_z} in front "
                         f"of the camera (first: pixel {[float(box[2] + col), float(box[0] + row)]})")
    return x, y


def pixel_to_ground(
    pixels: np.ndarray,
    cam_pos: np.ndarray,
    R_wc: np.ndarray,
    intr: CameraIntrinsics,
    plane_z: float = 0.0,
) -> np.ndarray:
    """Pixels (N, 2) -> points (N, 3) in m where their rays meet the plane z = plane_z (Eq. 5).

    Raises ValueError if any ray is parallel to the plane or meets it behind the camera.
    """
    cam_pos, R_wc = _check_pose(cam_pos, R_wc)
    points, valid = ray_plane_intersection(pixels, cam_pos, R_wc, intr, plane_z)
    if not np.all(valid):
        bad = np.flatnonzero(~valid)
        raise ValueError(
            f"{bad.size} pixel ray(s) do not meet the plane z={plane_z} in front of the camera "
            f"(first: pixel {np.asarray(pixels, dtype=float)[bad[0]].tolist()})"
        )
    return points


def image_corners(intr: CameraIntrinsics) -> np.ndarray:
    """The 4 image corners (4, 2) in px: top-left, top-right, bottom-right, bottom-left."""
    w, h = float(intr.width_px), float(intr.height_px)
    return np.array([[0.0, 0.0], [w, 0.0], [w, h], [0.0, h]])


def ground_footprint(
    cam_pos: np.ndarray, R_wc: np.ndarray, intr: CameraIntrinsics, plane_z: float = 0.0
) -> np.ndarray:
    """World points (4, 3) in m seen at the image corners (top-left, top-right, bottom-right, bottom-left).

    Raises ValueError if a corner ray does not meet the plane (horizon in view).
    """
    return pixel_to_ground(image_corners(intr), cam_pos, R_wc, intr, plane_z)


def in_view(
    points_world: np.ndarray,
    cam_pos: np.ndarray,
    R_wc: np.ndarray,
    intr: CameraIntrinsics,
    near_m: float,
    far_m: float,
) -> np.ndarray:
    """Bool mask (N,): the point projects inside the image and its depth z_c lies in [near_m, far_m]."""
    if not 0.0 <= near_m < far_m:
        raise ValueError(f"clipping planes need 0 <= near_m < far_m, got near_m={near_m!r}, far_m={far_m!r}")
    pixels, depth = project(points_world, cam_pos, R_wc, intr)
    with np.errstate(invalid="ignore"):
        inside = (
            (pixels[:, 0] >= 0.0)
            & (pixels[:, 0] < intr.width_px)
            & (pixels[:, 1] >= 0.0)
            & (pixels[:, 1] < intr.height_px)
        )
    return inside & (depth >= near_m) & (depth <= far_m)
