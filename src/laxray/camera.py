"""Pinhole camera: intrinsics, pose, rays and projection (OpenCV conventions).

Camera frame: x right, y down, z forward along the optical axis; depth is that z. Pixel
``(u, v)`` has its centre at integer coordinates and looks along
``((u - cx) / fx, (v - cy) / fy, 1)``. The pose is the 4 x 4 camera-to-world matrix, world being
the shelf frame (x right across the shelf, y into it, z up).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from functools import cached_property

import numpy as np

#: Default image size, as the paper's perception data (Section IV-A).
DEFAULT_RESOLUTION = 256
#: Horizontal field of view of a PrimeSense Carmine, degrees.
PRIMESENSE_HFOV_DEG = 58.0


class CameraError(ValueError):
    """A camera description that cannot be used."""


def look_at(position: np.ndarray, target: np.ndarray) -> np.ndarray:
    """Camera-to-world pose at ``position`` looking at ``target`` with world z up (image y down).

    Parameters
    ----------
    position, target : numpy.ndarray
        World points, shape ``(3,)``.

    Returns
    -------
    numpy.ndarray
        ``(4, 4)`` camera-to-world matrix.
    """
    position = np.asarray(position, dtype=float)
    forward = np.asarray(target, dtype=float) - position
    forward /= np.linalg.norm(forward)
    right = np.cross(forward, np.array([0.0, 0.0, 1.0]))
    if np.linalg.norm(right) < 1e-9:
        raise CameraError("camera cannot look straight up or down")
    right /= np.linalg.norm(right)
    down = np.cross(forward, right)
    pose = np.eye(4)
    pose[:3, 0] = right
    pose[:3, 1] = down
    pose[:3, 2] = forward
    pose[:3, 3] = position
    return pose


@dataclass(frozen=True, eq=False)
class Camera:
    """Intrinsics and pose of a pinhole depth camera.

    Parameters
    ----------
    width, height : int
        Image size in pixels.
    fx, fy, cx, cy : float
        Focal lengths and principal point in pixels.
    camera_to_world : numpy.ndarray
        ``(4, 4)`` rigid transform from the camera frame to the shelf (world) frame.
    """

    width: int
    height: int
    fx: float
    fy: float
    cx: float
    cy: float
    camera_to_world: np.ndarray = field(repr=False)

    def __post_init__(self) -> None:
        pose = np.array(self.camera_to_world, dtype=float) + 0.0  # + 0.0 turns -0.0 into 0.0
        if pose.shape != (4, 4) or not np.all(np.isfinite(pose)):
            raise CameraError("camera_to_world must be a finite 4 x 4 matrix")
        rot = pose[:3, :3]
        if (not np.allclose(rot.T @ rot, np.eye(3), atol=1e-6) or np.linalg.det(rot) <= 0
                or not np.allclose(pose[3], [0, 0, 0, 1], atol=1e-9)):
            raise CameraError("camera_to_world must be a rigid transform (rotation + translation)")
        for name in ("width", "height", "fx", "fy", "cx", "cy"):
            v = getattr(self, name)
            if isinstance(v, bool) or not isinstance(v, int | float | np.integer | np.floating):
                raise CameraError(f"camera {name} must be a number, got {v!r}")
        if int(self.width) != self.width or int(self.height) != self.height:
            raise CameraError("camera width and height must be integers")
        if self.width <= 0 or self.height <= 0:
            raise CameraError("camera width and height must be positive")
        for name in ("fx", "fy"):
            v = getattr(self, name)
            if not (math.isfinite(v) and v > 0):
                raise CameraError(f"camera {name} must be positive, got {v}")
        for name in ("cx", "cy"):
            if not math.isfinite(getattr(self, name)):
                raise CameraError(f"camera {name} must be finite")
        pose.setflags(write=False)
        object.__setattr__(self, "camera_to_world", pose)
        object.__setattr__(self, "width", int(self.width))
        object.__setattr__(self, "height", int(self.height))
        for name in ("fx", "fy", "cx", "cy"):
            object.__setattr__(self, name, float(getattr(self, name)))

    # -- value semantics ------------------------------------------------------------------
    @cached_property
    def key(self) -> bytes:
        """Bytes that identify this camera exactly (for caches)."""
        head = np.array([self.width, self.height, self.fx, self.fy, self.cx, self.cy])
        return head.tobytes() + self.camera_to_world.tobytes()

    def __eq__(self, other: object) -> bool:
        return isinstance(other, Camera) and self.key == other.key

    def __hash__(self) -> int:
        return hash(self.key)

    # -- derived quantities ---------------------------------------------------------------
    @property
    def K(self) -> np.ndarray:  # noqa: N802 - the usual name
        """The 3 x 3 intrinsic matrix."""
        return np.array([[self.fx, 0.0, self.cx], [0.0, self.fy, self.cy], [0.0, 0.0, 1.0]])

    @property
    def position(self) -> np.ndarray:
        """Optical centre in the world frame."""
        return self.camera_to_world[:3, 3].copy()

    @property
    def rotation(self) -> np.ndarray:
        """Camera-to-world rotation (columns: camera x, y, z axes in world)."""
        return self.camera_to_world[:3, :3].copy()

    @cached_property
    def world_to_camera(self) -> np.ndarray:
        """Inverse pose."""
        inv = np.eye(4)
        rot = self.camera_to_world[:3, :3]
        inv[:3, :3] = rot.T
        inv[:3, 3] = -rot.T @ self.camera_to_world[:3, 3]
        inv.setflags(write=False)
        return inv

    def ray_directions(self) -> np.ndarray:
        """World-frame ray of every pixel, scaled so its camera-z component is 1.

        Returns
        -------
        numpy.ndarray
            ``(height, width, 3)``; a point at depth ``z`` on pixel ``(u, v)`` is
            ``position + z * rays[v, u]``.
        """
        u = (np.arange(self.width) - self.cx) / self.fx
        v = (np.arange(self.height) - self.cy) / self.fy
        uu, vv = np.meshgrid(u, v)
        cam = np.stack([uu, vv, np.ones_like(uu)], axis=-1)
        return cam @ self.camera_to_world[:3, :3].T

    def project(self, points: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Project world points to pixel coordinates.

        Parameters
        ----------
        points : numpy.ndarray
            ``(..., 3)`` world points.

        Returns
        -------
        u, v, depth : numpy.ndarray
            Pixel coordinates (OpenCV, centres at integers) and camera-frame depth.
        """
        p = np.asarray(points, dtype=float)
        cam = p @ self.world_to_camera[:3, :3].T + self.world_to_camera[:3, 3]
        z = cam[..., 2]
        with np.errstate(divide="ignore", invalid="ignore"):
            u = self.fx * cam[..., 0] / z + self.cx
            v = self.fy * cam[..., 1] / z + self.cy
        return u, v, z

    def sees(self, points: np.ndarray, margin: float = 0.0) -> bool:
        """Whether every world point projects in front of the camera and inside the image,
        at least ``margin`` pixels from its border."""
        u, v, z = self.project(np.asarray(points, dtype=float).reshape(-1, 3))
        lo = -0.5 + margin
        return bool(np.all(z > 0) and np.all((u >= lo) & (u <= self.width - 0.5 - margin))
                    and np.all((v >= lo) & (v <= self.height - 0.5 - margin)))

    def backproject(self, depth: np.ndarray) -> np.ndarray:
        """World points of a depth image, shape ``(height, width, 3)``."""
        depth = np.asarray(depth, dtype=float)
        return self.position + depth[..., None] * self.ray_directions()

    # -- file format ----------------------------------------------------------------------
    def to_dict(self) -> dict:
        """The scene-file form of this camera."""
        return {
            "width": self.width,
            "height": self.height,
            "fx": self.fx,
            "fy": self.fy,
            "cx": self.cx,
            "cy": self.cy,
            "camera_to_world": self.camera_to_world.tolist(),
        }

    @classmethod
    def from_dict(cls, data: dict) -> Camera:
        """Read the scene-file form; raises :class:`CameraError` naming a missing field."""
        if not isinstance(data, dict):
            raise CameraError("camera must be an object")
        missing = [k for k in ("width", "height", "fx", "fy", "cx", "cy", "camera_to_world")
                   if k not in data]
        if missing:
            raise CameraError(f"camera is missing {', '.join(missing)}")
        try:
            pose = np.array(data["camera_to_world"], dtype=float)
            return cls(data["width"], data["height"], data["fx"], data["fy"], data["cx"],
                       data["cy"], pose)
        except (TypeError, ValueError) as exc:
            if isinstance(exc, CameraError):
                raise
            raise CameraError(f"camera has a malformed field: {exc}") from None

    # -- construction ---------------------------------------------------------------------
    @classmethod
    def default(cls, shelf_width: float = 0.6, shelf_depth: float = 0.6,
                shelf_height: float = 0.6, resolution: int = DEFAULT_RESOLUTION) -> Camera:
        """PrimeSense-like camera in front of the open face, above the floor, pitched down.

        58 degree horizontal field of view, square pixels. The pose scales with the shelf: the
        camera stands ``0.98 (W / 2) / tan(29 deg)`` in front of the opening at half the shelf
        height, pitched down so that the front edge of the floor lies at 90 % of the image
        height; the front corners of the floor then sit just inside the image (the pitch brings
        them in) and the whole floor is in view.
        """
        f = 0.5 * resolution / math.tan(math.radians(PRIMESENSE_HFOV_DEG / 2))
        c = (resolution - 1) / 2.0
        position, target = _default_pose(shelf_width, shelf_depth, shelf_height)
        return cls(resolution, resolution, f, f, c, c, look_at(position, target))

    def jittered(self, rng: np.random.Generator, translation: float = 0.03,
                 rotation_deg: float = 3.0, keep_in_view: np.ndarray | None = None,
                 tries: int = 1000) -> Camera:
        """A random pose around this one.

        Position uniform in a cube of half-side ``translation`` metres, then a rotation of up to
        ``rotation_deg`` about each camera axis. With ``keep_in_view`` (world points, e.g. the
        shelf floor's corners), poses that lose any of them are drawn again.
        """
        for _ in range(tries):
            pose = self.camera_to_world.copy()
            pose[:3, 3] += rng.uniform(-translation, translation, size=3)
            angles = np.radians(rng.uniform(-rotation_deg, rotation_deg, size=3))
            pose[:3, :3] = pose[:3, :3] @ _euler(*angles)
            cam = Camera(self.width, self.height, self.fx, self.fy, self.cx, self.cy, pose)
            if keep_in_view is None or cam.sees(keep_in_view):
                return cam
        raise CameraError("no jittered pose keeps the given points in view")


def _default_pose(w: float, d: float, h: float) -> tuple[np.ndarray, np.ndarray]:
    # 0.98 of the distance at which a level camera would just fit the floor's front corners
    # (x = +-w/2 at y = 0) in the 58 degree field of view: the downward pitch brings them in by a
    # few pixels. Half the shelf height up, pitched so the floor's front edge is at 90 % of the
    # image height.
    half = math.radians(PRIMESENSE_HFOV_DEG / 2)
    back = 0.98 * (w / 2) / math.tan(half)
    up = 0.5 * h
    pitch = math.atan2(up, back) - math.atan(0.8 * math.tan(half))
    position = np.array([0.0, -back, up])
    target = position + np.array([0.0, math.cos(pitch), -math.sin(pitch)])
    return position, target


def _euler(ax: float, ay: float, az: float) -> np.ndarray:
    cx, sx, cy, sy, cz, sz = (math.cos(ax), math.sin(ax), math.cos(ay), math.sin(ay),
                              math.cos(az), math.sin(az))
    rx = np.array([[1, 0, 0], [0, cx, -sx], [0, sx, cx]])
    ry = np.array([[cy, 0, sy], [0, 1, 0], [-sy, 0, cy]])
    rz = np.array([[cz, -sz, 0], [sz, cz, 0], [0, 0, 1]])
    return rz @ ry @ rx
