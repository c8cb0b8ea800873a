"""Reading and writing the files a real camera driver writes: images, intrinsics, poses.

Formats (``docs/plan.md``):

* **Depth** in one of the two ROS REP 118 encodings: a single-channel 16-bit PNG of millimetres
  (``16UC1``; 0 = no reading), or a ``.npy`` of float metres (``32FC1``; NaN = no reading; 0,
  negative and infinite values are read as no reading too). A ``.npy`` of unsigned 16-bit
  integers is read as millimetres.
* **Colour**: an 8-bit RGB (or RGBA, alpha ignored) PNG, registered to the depth image.
* **camera.json**: ``width``, ``height``, the intrinsics as ``fx``, ``fy``, ``cx``, ``cy`` or as
  ``K`` (3 x 3, or 9 numbers row-major, as a ROS ``CameraInfo``), and ``camera_to_world``, the
  4 x 4 camera-to-shelf pose (OpenCV camera axes, ``docs/frames.md``).
* **shelf.json**: the interior ``width``, ``depth``, ``height`` in metres, at the top level or
  under ``"shelf"`` (so a scene file serves too).
* **A pose file** (``--base-from-camera``): a 4 x 4 matrix, either the whole JSON document or
  under ``"matrix"``, or ``{"translation": [x, y, z], "rotation": [qx, qy, qz, qw]}`` (a ROS
  ``Transform``).

Every reader raises :class:`FrameError` with a message that names the file and the problem.
"""

from __future__ import annotations

import io
import json
import math
import os
from pathlib import Path
from typing import Any

import numpy as np

from ..camera import Camera, CameraError
from ..scene import SceneError, Shelf, write_atomic

__all__ = ["FrameError", "depth_png_bytes", "read_camera", "read_depth", "read_pose",
           "read_rgb", "read_shelf", "rgb_png_bytes", "write_frame"]

#: Largest depth a 16-bit millimetre PNG holds, metres.
MAX_PNG_DEPTH = 65.535


class FrameError(ValueError):
    """A frame file that cannot be used; the message names the file and the problem."""


# ---------------------------------------------------------------------------------------------
# depth


def depth_to_mm(depth: np.ndarray) -> np.ndarray:
    """Float metres (NaN = no reading) to uint16 millimetres (0 = no reading), rounded.

    Readings beyond :data:`MAX_PNG_DEPTH` and non-positive ones become 0.
    """
    z = np.asarray(depth, dtype=np.float64)
    ok = np.isfinite(z) & (z > 0) & (z * 1000.0 < 65535.5)
    mm = np.zeros(z.shape, dtype=np.uint16)
    mm[ok] = np.round(z[ok] * 1000.0).astype(np.uint16)
    return mm


def mm_to_depth(mm: np.ndarray) -> np.ndarray:
    """uint16 millimetres (0 = no reading) to float32 metres (NaN = no reading)."""
    a = np.asarray(mm)
    out = a.astype(np.float32) / np.float32(1000.0)
    out[a == 0] = np.nan
    return out


def depth_png_bytes(depth: np.ndarray) -> bytes:
    """A 16-bit millimetre PNG of a depth image in metres (REP 118 ``16UC1``)."""
    from PIL import Image

    buf = io.BytesIO()
    Image.fromarray(depth_to_mm(depth)).save(buf, format="PNG")
    return buf.getvalue()


def read_depth(path: str | os.PathLike) -> np.ndarray:
    """A depth image in float32 metres, NaN where no reading.

    Parameters
    ----------
    path : str or os.PathLike
        ``.png`` (16-bit millimetres, 0 = no reading) or ``.npy`` (float metres, NaN = no
        reading; uint16 millimetres).

    Raises
    ------
    FrameError
        Unreadable file, wrong encoding or shape.
    """
    p = Path(path)
    suffix = p.suffix.lower()
    if suffix == ".npy":
        try:
            a = np.load(p, allow_pickle=False)
        except (OSError, ValueError, EOFError) as exc:
            raise FrameError(f"depth {p}: cannot read it as a .npy array ({exc})") from None
        if a.ndim == 3 and a.shape[-1] == 1:
            a = a[..., 0]
        if a.ndim != 2:
            raise FrameError(f"depth {p}: expected a 2-D image, got shape {a.shape}")
        if a.dtype == np.uint16:
            return mm_to_depth(a)
        if a.dtype.kind != "f":
            raise FrameError(f"depth {p}: a .npy depth must hold float metres (or uint16 "
                             f"millimetres), got {a.dtype}")
        z = a.astype(np.float32)
        z[~(np.isfinite(z) & (z > 0))] = np.nan
        return z
    if suffix == ".png":
        img = _open_image(p, "depth")
        if img.mode not in ("I;16", "I;16B", "I;16L", "I"):
            raise FrameError(f"depth {p}: a depth PNG must be single-channel 16-bit "
                             f"millimetres, got PIL mode {img.mode}")
        a = np.asarray(img)
        if a.ndim != 2:
            raise FrameError(f"depth {p}: expected a single-channel image, got shape {a.shape}")
        if a.dtype != np.uint16:
            if a.size and (a.min() < 0 or a.max() > 65535):
                raise FrameError(f"depth {p}: values outside 0-65535 millimetres")
            a = a.astype(np.uint16)
        return mm_to_depth(a)
    raise FrameError(f"depth {p}: unknown format {suffix or '(no suffix)'} (use a 16-bit .png "
                     "in millimetres or a float .npy in metres)")


# ---------------------------------------------------------------------------------------------
# colour


def rgb_png_bytes(rgb: np.ndarray) -> bytes:
    """An 8-bit RGB PNG of an ``(h, w, 3)`` uint8 image."""
    from PIL import Image

    a = np.asarray(rgb)
    if a.ndim != 3 or a.shape[-1] != 3 or a.dtype != np.uint8:
        raise ValueError(f"rgb must be an (h, w, 3) uint8 image, got {a.dtype} {a.shape}")
    buf = io.BytesIO()
    Image.fromarray(a).save(buf, format="PNG")
    return buf.getvalue()


def read_rgb(path: str | os.PathLike) -> np.ndarray:
    """An ``(h, w, 3)`` uint8 colour image from an 8-bit RGB or RGBA PNG (or JPEG)."""
    p = Path(path)
    img = _open_image(p, "colour image")
    if img.mode == "RGBA":
        img = img.convert("RGB")
    if img.mode != "RGB":
        raise FrameError(f"colour image {p}: expected 8-bit RGB, got PIL mode {img.mode}")
    return np.asarray(img, dtype=np.uint8).copy()


def _open_image(p: Path, what: str):
    from PIL import Image, UnidentifiedImageError

    try:
        img = Image.open(p)
        img.load()
    except FileNotFoundError:
        raise FrameError(f"{what} {p}: no such file") from None
    except (OSError, UnidentifiedImageError, ValueError) as exc:
        raise FrameError(f"{what} {p}: cannot read it as an image ({exc})") from None
    return img


# ---------------------------------------------------------------------------------------------
# JSON files


def _read_json(path: str | os.PathLike, what: str) -> Any:
    p = Path(path)
    try:
        return json.loads(p.read_text(encoding="utf-8"))
    except FileNotFoundError:
        raise FrameError(f"{what} {p}: no such file") from None
    except (OSError, UnicodeDecodeError) as exc:
        raise FrameError(f"{what} {p}: cannot read it ({exc})") from None
    except json.JSONDecodeError as exc:
        raise FrameError(f"{what} {p}: not valid JSON ({exc})") from None


def camera_dict(camera: Camera) -> dict[str, Any]:
    """The ``camera.json`` form of a camera (its scene-file form plus ``K``)."""
    d = camera.to_dict()
    d["K"] = camera.K.tolist()
    return d


def read_camera(path: str | os.PathLike) -> Camera:
    """The camera (intrinsics and camera-to-shelf pose) of a ``camera.json``."""
    p = Path(path)
    data = _read_json(p, "camera")
    if not isinstance(data, dict):
        raise FrameError(f"camera {p}: expected a JSON object")
    data = dict(data)
    if "K" in data and not all(k in data for k in ("fx", "fy", "cx", "cy")):
        try:
            k = np.asarray(data["K"], dtype=float).reshape(3, 3)
        except (TypeError, ValueError):
            raise FrameError(f"camera {p}: K must be 3 x 3 (or 9 numbers row-major)") from None
        if abs(k[0, 1]) > 1e-9 or np.any(np.abs(k[2] - [0, 0, 1]) > 1e-9) or abs(k[1, 0]) > 1e-9:
            raise FrameError(f"camera {p}: K must be [[fx, 0, cx], [0, fy, cy], [0, 0, 1]]")
        data.update(fx=k[0, 0], fy=k[1, 1], cx=k[0, 2], cy=k[1, 2])
    try:
        return Camera.from_dict(data)
    except CameraError as exc:
        raise FrameError(f"camera {p}: {exc}") from None


def read_shelf(path: str | os.PathLike) -> Shelf:
    """The shelf interior of a ``shelf.json`` (or of a scene file's ``"shelf"``)."""
    p = Path(path)
    data = _read_json(p, "shelf")
    if isinstance(data, dict) and isinstance(data.get("shelf"), dict):
        data = data["shelf"]
    if not isinstance(data, dict):
        raise FrameError(f"shelf {p}: expected a JSON object with width, depth, height")
    missing = [k for k in ("width", "depth", "height") if k not in data]
    if missing:
        raise FrameError(f"shelf {p}: missing {', '.join(missing)}")
    try:
        return Shelf(data["width"], data["depth"], data["height"])
    except SceneError as exc:
        raise FrameError(f"shelf {p}: {exc}") from None


def read_pose(path: str | os.PathLike) -> np.ndarray:
    """A 4 x 4 rigid transform from a pose file (matrix, or translation + quaternion)."""
    p = Path(path)
    data = _read_json(p, "pose")
    if isinstance(data, dict) and "matrix" in data:
        data = data["matrix"]
    if isinstance(data, dict):
        try:
            t = np.asarray(data["translation"], dtype=float).reshape(3)
            q = np.asarray(data["rotation"], dtype=float).reshape(4)
        except (KeyError, TypeError, ValueError):
            raise FrameError(f"pose {p}: expected a 4 x 4 matrix, or translation [x, y, z] "
                             "and rotation [qx, qy, qz, qw]") from None
        n = float(np.linalg.norm(q))
        if not (math.isfinite(n) and abs(n - 1.0) < 1e-3):
            raise FrameError(f"pose {p}: the rotation quaternion must have unit length, got "
                             f"{n:.6g}")
        m = np.eye(4)
        m[:3, :3] = _quaternion_matrix(q / n)
        m[:3, 3] = t
    else:
        try:
            m = np.asarray(data, dtype=float).reshape(4, 4)
        except (TypeError, ValueError):
            raise FrameError(f"pose {p}: expected a 4 x 4 matrix") from None
    r = m[:3, :3]
    if (not np.all(np.isfinite(m)) or not np.allclose(r.T @ r, np.eye(3), atol=1e-5)
            or np.linalg.det(r) <= 0 or not np.allclose(m[3], [0, 0, 0, 1], atol=1e-9)):
        raise FrameError(f"pose {p}: not a rigid transform (rotation + translation)")
    return m


def _quaternion_matrix(q: np.ndarray) -> np.ndarray:
    x, y, z, w = q
    return np.array([
        [1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w)],
        [2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w)],
        [2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y)],
    ])


# ---------------------------------------------------------------------------------------------
# writing a frame


def write_frame(folder: str | os.PathLike, depth: np.ndarray, rgb: np.ndarray,
                camera: Camera, shelf: Shelf | None = None) -> list[Path]:
    """Write ``rgb.png``, ``depth.png``, ``camera.json`` (and ``shelf.json``) into ``folder``.

    Each file goes through a temporary file and a rename. Returns the paths written.
    """
    d = Path(folder)
    files = [(d / "rgb.png", rgb_png_bytes(rgb)), (d / "depth.png", depth_png_bytes(depth)),
             (d / "camera.json", (json.dumps(camera_dict(camera), indent=2) + "\n").encode())]
    if shelf is not None:
        files.append((d / "shelf.json", (json.dumps(shelf.to_dict(), indent=2) + "\n").encode()))
    for path, data in files:
        write_atomic(path, data)
    return [p for p, _ in files]
