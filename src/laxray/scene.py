"""Ground truth: the shelf, its bodies, the target and the camera; scene files.

A :class:`Scene` is immutable; physics returns new scenes. Only the simulator and the scorer read
it: perception and policies get an :class:`~laxray.observation.Observation`.
"""

from __future__ import annotations

import json
import math
import os
import tempfile
from collections.abc import Iterable
from dataclasses import dataclass, field, fields, replace
from functools import cached_property
from pathlib import Path
from typing import Any

import numpy as np

from .camera import Camera, CameraError
from .geometry import Footprint, box_vertices, polygon_is_convex_ccw

FORMAT = "laxray-scene"
VERSION = 1
KINDS = ("box", "cylinder", "prism")
#: Overlap (metres) tolerated between bodies or with walls, for rounding in files and pushes.
TOLERANCE = 1e-6

TARGET_COLOR = (40, 190, 60)
_PALETTE = (
    (200, 80, 70), (70, 110, 200), (220, 170, 60), (150, 90, 170), (90, 170, 190),
    (210, 120, 50), (120, 120, 130), (180, 70, 130), (110, 80, 50), (60, 150, 140),
)


class SceneError(ValueError):
    """A scene that cannot be used; the message names the body and the problem."""


def default_color(body_id: int) -> tuple[int, int, int]:
    """Colour of an occluder that has none in its file (never green)."""
    return _PALETTE[(body_id - 1) % len(_PALETTE)]


@dataclass(frozen=True)
class Shelf:
    """Shelf interior: ``x`` in ``[-width/2, width/2]``, ``y`` in ``[0, depth]``, ``z`` in
    ``[0, height]``; the face at ``y = 0`` is open. Metres."""

    width: float = 0.6
    depth: float = 0.6
    height: float = 0.6

    def __post_init__(self) -> None:
        for name in ("width", "depth", "height"):
            v = getattr(self, name)
            if (isinstance(v, bool) or not isinstance(v, int | float) or not math.isfinite(v)
                    or v <= 0):
                raise SceneError(f"shelf {name} must be a positive number, got {v!r}")
            object.__setattr__(self, name, float(v))

    def to_dict(self) -> dict:
        """The scene-file form."""
        return {"width": self.width, "depth": self.depth, "height": self.height}


@dataclass(frozen=True, eq=False)
class Body:
    """An extruded convex shape standing on the shelf floor.

    Parameters
    ----------
    id : int
        Identifier >= 1 (also its segmentation label).
    kind : str
        ``"box"``, ``"cylinder"`` or ``"prism"``.
    height : float
        Extrusion height from the floor, metres.
    center : tuple of float, optional
        Footprint centre ``(x, y)`` of a box or cylinder.
    size : tuple of float, optional
        Box footprint side lengths ``(sx, sy)`` before ``yaw``.
    yaw : float
        Box rotation about +z, radians, counter-clockwise seen from above.
    radius : float, optional
        Cylinder radius.
    footprint : tuple of (x, y), optional
        Prism footprint polygon, counter-clockwise.
    color : tuple of int
        RGB, 0-255.
    """

    id: int
    kind: str
    height: float
    center: tuple[float, float] | None = None
    size: tuple[float, float] | None = None
    yaw: float = 0.0
    radius: float | None = None
    footprint: tuple[tuple[float, float], ...] | None = None
    color: tuple[int, int, int] = field(default=(128, 128, 128))

    @cached_property
    def shape(self) -> Footprint:
        """The footprint as a rounded convex polygon."""
        if self.kind == "box":
            return Footprint(box_vertices(self.center, self.size, self.yaw), 0.0)
        if self.kind == "cylinder":
            return Footprint(np.array([self.center], dtype=float), float(self.radius))
        return Footprint(np.array(self.footprint, dtype=float), 0.0)

    def translated(self, dx: float, dy: float) -> Body:
        """The same body moved by ``(dx, dy)`` (pushes never rotate a body)."""
        # a copy of the fields alone (what dataclasses.replace makes, without its overhead:
        # pushes in planning make many); the cached shape and position are not carried
        new = object.__new__(Body)
        d = new.__dict__
        for name in _BODY_FIELDS:
            d[name] = self.__dict__[name]
        if self.kind == "prism":
            d["footprint"] = tuple((x + dx, y + dy) for x, y in self.footprint)
        else:
            cx, cy = self.center
            d["center"] = (cx + dx, cy + dy)
        return new

    @cached_property
    def position(self) -> tuple[float, float]:
        """Reference point: the centre, or a prism's vertex mean."""
        if self.kind == "prism":
            n = len(self.footprint)
            return (sum(p[0] for p in self.footprint) / n, sum(p[1] for p in self.footprint) / n)
        return self.center

    @property
    def extent(self) -> tuple[float, float, float]:
        """Axis-aligned size ``(dx, dy, height)`` of the body."""
        x0, y0, x1, y1 = self.shape.bounds
        return x1 - x0, y1 - y0, self.height

    def to_dict(self) -> dict:
        """The scene-file form."""
        d: dict[str, Any] = {"id": self.id, "kind": self.kind}
        if self.kind == "box":
            d.update(center=list(self.center), size=list(self.size), yaw=self.yaw)
        elif self.kind == "cylinder":
            d.update(center=list(self.center), radius=self.radius)
        else:
            d["footprint"] = [list(p) for p in self.footprint]
        d["height"] = self.height
        d["color"] = list(self.color)
        return d


_BODY_FIELDS = tuple(f.name for f in fields(Body))


@dataclass(frozen=True, eq=False)
class Scene:
    """Ground truth of one shelf: its bodies, which is the target, and the camera.

    Construct through :meth:`from_dict`, :func:`load_scene` or
    :func:`~laxray.sim.generate.generate_scene`; :meth:`validate` checks the invariants.
    """

    shelf: Shelf
    camera: Camera
    bodies: tuple[Body, ...]
    target_id: int
    meta: dict = field(default_factory=dict, repr=False)

    # -- lookups --------------------------------------------------------------------------
    @cached_property
    def _index(self) -> dict[int, int]:
        return {b.id: i for i, b in enumerate(self.bodies)}

    def body(self, body_id: int) -> Body:
        """The body with this id; raises ``KeyError`` naming it."""
        try:
            return self.bodies[self._index[body_id]]
        except KeyError:
            raise KeyError(f"no body with id {body_id}") from None

    def has_body(self, body_id: int) -> bool:
        """Whether a body with this id exists."""
        return body_id in self._index

    @property
    def target(self) -> Body:
        """The target body."""
        return self.body(self.target_id)

    @property
    def occluders(self) -> tuple[Body, ...]:
        """Every body but the target."""
        return tuple(b for b in self.bodies if b.id != self.target_id)

    def with_bodies(self, bodies: Iterable[Body]) -> Scene:
        """A copy with other bodies (same shelf, camera, target)."""
        return replace(self, bodies=tuple(bodies))

    def with_moved(self, bodies: Iterable[Body], moved: Iterable[int]) -> Scene:
        """A copy with other bodies where only those at the indices ``moved`` changed, and only
        by a translation: the packed arrays are this scene's with those rows replaced."""
        new = self.with_bodies(bodies)
        if "packed" in self.__dict__:
            new.__dict__["packed"] = self.packed.with_rows(new.bodies, moved)
        return new

    def with_camera(self, camera: Camera) -> Scene:
        """A copy seen from another camera."""
        return replace(self, camera=camera)

    # -- packed arrays for the compiled kernels -------------------------------------------
    @cached_property
    def packed(self) -> PackedBodies:
        """Footprints as padded arrays, in body order."""
        return PackedBodies.from_bodies(self.bodies)

    # -- validation -----------------------------------------------------------------------
    def validate(self) -> Scene:
        """Check ids, sizes, overlaps and walls; raise :class:`SceneError` or return self."""
        ids = [b.id for b in self.bodies]
        if not self.bodies:
            raise SceneError("scene has no bodies")
        seen: set[int] = set()
        for i in ids:
            if i in seen:
                raise SceneError(f"body id {i} is used twice")
            seen.add(i)
        if self.target_id not in seen:
            raise SceneError(f"target_id {self.target_id} names no body")
        for b in self.bodies:
            _check_body_inside(b, self.shelf)
        shapes = [b.shape for b in self.bodies]
        for i in range(len(shapes)):
            bi = shapes[i].bounds
            for j in range(i + 1, len(shapes)):
                bj = shapes[j].bounds
                if bi[2] < bj[0] or bj[2] < bi[0] or bi[3] < bj[1] or bj[3] < bi[1]:
                    continue
                g = shapes[i].gap(shapes[j])
                if g < -TOLERANCE:
                    raise SceneError(f"bodies {self.bodies[i].id} and {self.bodies[j].id} "
                                     f"overlap by {-g * 1000:.2f} mm")
        return self

    # -- file format ----------------------------------------------------------------------
    def to_dict(self) -> dict:
        """The scene-file form (see ``docs/scene-format.md``)."""
        d = {
            "format": FORMAT,
            "version": VERSION,
            "shelf": self.shelf.to_dict(),
            "camera": self.camera.to_dict(),
            "target_id": self.target_id,
            "bodies": [b.to_dict() for b in self.bodies],
        }
        if self.meta:
            d["meta"] = self.meta
        return d

    @classmethod
    def from_dict(cls, data: Any) -> Scene:
        """Parse and validate the scene-file form; raises :class:`SceneError`."""
        if not isinstance(data, dict):
            raise SceneError("a scene file must hold a JSON object")
        if data.get("format") != FORMAT:
            raise SceneError(f"unknown format {data.get('format')!r} (expected {FORMAT!r})")
        if data.get("version") != VERSION:
            raise SceneError(f"unsupported version {data.get('version')!r} "
                             f"(this laxray reads version {VERSION})")
        for key in ("shelf", "camera", "bodies"):
            if key not in data:
                raise SceneError(f"scene is missing the field {key!r}")
        sh = data["shelf"]
        if not isinstance(sh, dict):
            raise SceneError("shelf must be an object with width, depth, height")
        missing = [k for k in ("width", "depth", "height") if k not in sh]
        if missing:
            raise SceneError(f"shelf is missing {', '.join(missing)}")
        shelf = Shelf(sh["width"], sh["depth"], sh["height"])
        try:
            camera = Camera.from_dict(data["camera"])
        except CameraError as exc:
            raise SceneError(str(exc)) from None
        raw = data["bodies"]
        if not isinstance(raw, list) or not raw:
            raise SceneError("bodies must be a non-empty list")
        bodies = tuple(_body_from_dict(b, k, data.get("target_id")) for k, b in enumerate(raw))
        flagged = [b["id"] for b in raw if isinstance(b, dict) and b.get("target") is True]
        target = data.get("target_id")
        if isinstance(target, list):
            if len(target) != 1:
                raise SceneError(f"a scene has exactly one target, got target_id {target}")
            target = target[0]
        if len(flagged) > 1:
            raise SceneError(f"a scene has exactly one target, bodies {flagged} are all "
                             "marked as target")
        if target is None:
            if not flagged:
                raise SceneError("scene has no target (set target_id)")
            target = flagged[0]
        if flagged and flagged[0] != target:
            raise SceneError(f"two targets: target_id is {target} but body {flagged[0]} "
                             "is marked as target")
        if not _is_int(target):
            raise SceneError(f"target_id must be an integer, got {target!r}")
        meta = data.get("meta") if isinstance(data.get("meta"), dict) else {}
        return cls(shelf, camera, bodies, int(target), dict(meta)).validate()


@dataclass(frozen=True, eq=False)
class PackedBodies:
    """Footprints of many bodies as padded arrays (what the numba kernels take)."""

    ids: np.ndarray        # (n,) int64
    verts: np.ndarray      # (n, m, 2) float64, rows past nverts repeat the last vertex
    nverts: np.ndarray     # (n,) int64
    radii: np.ndarray      # (n,) float64
    heights: np.ndarray    # (n,) float64
    colors: np.ndarray     # (n, 3) float64 RGB

    @classmethod
    def from_bodies(cls, bodies: Iterable[Body]) -> PackedBodies:
        """Pack bodies' footprints."""
        bodies = list(bodies)
        shapes = [b.shape for b in bodies]
        m = max(len(s.vertices) for s in shapes)
        verts = np.empty((len(bodies), m, 2))
        nverts = np.empty(len(bodies), dtype=np.int64)
        for i, s in enumerate(shapes):
            k = len(s.vertices)
            verts[i, :k] = s.vertices
            verts[i, k:] = s.vertices[-1]
            nverts[i] = k
        return cls(np.array([b.id for b in bodies], dtype=np.int64), verts, nverts,
                   np.array([s.radius for s in shapes]), np.array([b.height for b in bodies]),
                   np.array([b.color for b in bodies], dtype=np.float64).reshape(-1, 3))

    def with_rows(self, bodies: tuple[Body, ...], rows: Iterable[int]) -> PackedBodies:
        """These arrays with the footprints of ``bodies[i]`` for ``i`` in ``rows`` (bodies
        translated, so ids, vertex counts, radii, heights and colours are shared)."""
        verts = self.verts.copy()
        for i in rows:
            v = bodies[i].shape.vertices
            k = len(v)
            verts[i, :k] = v
            verts[i, k:] = v[-1]
        return PackedBodies(self.ids, verts, self.nverts, self.radii, self.heights, self.colors)


def _is_int(v: Any) -> bool:
    return isinstance(v, int) and not isinstance(v, bool)


def _number(b: dict, key: str, who: str) -> float:
    if key not in b:
        raise SceneError(f"{who}: missing field {key!r}")
    v = b[key]
    if isinstance(v, bool) or not isinstance(v, int | float) or not math.isfinite(v):
        raise SceneError(f"{who}: {key} must be a finite number, got {v!r}")
    return float(v)


def _point(v: Any, who: str, key: str) -> tuple[float, float]:
    if (not isinstance(v, list | tuple) or len(v) != 2
            or not all(isinstance(c, int | float) and not isinstance(c, bool) for c in v)
            or not all(math.isfinite(c) for c in v)):
        raise SceneError(f"{who}: {key} must be two finite numbers [x, y], got {v!r}")
    return float(v[0]), float(v[1])


def _body_from_dict(b: Any, k: int, target_id: Any = None) -> Body:
    if not isinstance(b, dict):
        raise SceneError(f"bodies[{k}] must be an object")
    if "id" not in b:
        raise SceneError(f"bodies[{k}]: missing field 'id'")
    if not _is_int(b["id"]) or b["id"] < 1:
        raise SceneError(f"bodies[{k}]: id must be an integer >= 1, got {b['id']!r}")
    who = f"body {b['id']}"
    kind = b.get("kind")
    if kind not in KINDS:
        raise SceneError(f"{who}: unknown kind {kind!r} (expected one of {', '.join(KINDS)})")
    height = _number(b, "height", who)
    if height <= 0:
        raise SceneError(f"{who}: height must be positive, got {height}")
    is_target = b.get("target") is True or b["id"] == target_id
    color = b.get("color", TARGET_COLOR if is_target else default_color(b["id"]))
    if (not isinstance(color, list | tuple) or len(color) != 3
            or not all(_is_int(c) and 0 <= c <= 255 for c in color)):
        raise SceneError(f"{who}: color must be three integers 0-255, got {color!r}")
    color = tuple(int(c) for c in color)
    if kind == "box":
        if "center" not in b or "size" not in b:
            raise SceneError(f"{who}: a box needs 'center' and 'size'")
        center = _point(b["center"], who, "center")
        size = _point(b["size"], who, "size")
        if min(size) <= 0:
            raise SceneError(f"{who}: box size must be positive, got {list(size)}")
        yaw = _number(b, "yaw", who) if "yaw" in b else 0.0
        return Body(b["id"], kind, height, center=center, size=size, yaw=yaw, color=color)
    if kind == "cylinder":
        if "center" not in b:
            raise SceneError(f"{who}: a cylinder needs 'center'")
        center = _point(b["center"], who, "center")
        radius = _number(b, "radius", who)
        if radius <= 0:
            raise SceneError(f"{who}: cylinder radius must be positive, got {radius}")
        return Body(b["id"], kind, height, center=center, radius=radius, color=color)
    if "footprint" not in b:
        raise SceneError(f"{who}: a prism needs 'footprint'")
    fp = b["footprint"]
    if not isinstance(fp, list):
        raise SceneError(f"{who}: footprint must be a list of [x, y] points")
    pts = np.array([_point(p, who, "footprint point") for p in fp], dtype=float).reshape(-1, 2)
    why = polygon_is_convex_ccw(pts)
    if why:
        raise SceneError(f"{who}: {why}")
    e = np.roll(pts, -1, axis=0) - pts
    if np.sum(e[:, 0] * np.roll(e[:, 1], -1) - e[:, 1] * np.roll(e[:, 0], -1)) < 0:
        pts = pts[::-1]  # store counter-clockwise
    footprint = tuple((float(x), float(y)) for x, y in pts)
    return Body(b["id"], kind, height, footprint=footprint, color=color)


def _check_body_inside(b: Body, shelf: Shelf) -> None:
    x0, y0, x1, y1 = b.shape.bounds
    w = shelf.width / 2
    t = TOLERANCE
    problems = []
    if x0 < -w - t:
        problems.append(f"crosses the left wall by {(-w - x0) * 1000:.2f} mm")
    if x1 > w + t:
        problems.append(f"crosses the right wall by {(x1 - w) * 1000:.2f} mm")
    if y0 < -t:
        problems.append(f"sticks out of the open front by {-y0 * 1000:.2f} mm")
    if y1 > shelf.depth + t:
        problems.append(f"crosses the back wall by {(y1 - shelf.depth) * 1000:.2f} mm")
    if b.height > shelf.height + t:
        problems.append(f"is taller ({b.height:.3f} m) than the shelf ({shelf.height:.3f} m)")
    if problems:
        raise SceneError(f"body {b.id} " + " and ".join(problems))


# ---------------------------------------------------------------------------------------------
# files


def load_scene(path: str | os.PathLike) -> Scene:
    """Read and validate a scene file.

    Parameters
    ----------
    path : str or os.PathLike
        A JSON file in the ``laxray-scene`` format, version 1.

    Returns
    -------
    Scene

    Raises
    ------
    SceneError
        When the file cannot be read or is not a valid scene; the message names the problem.
    """
    p = Path(path)
    try:
        text = p.read_text()
    except OSError as exc:
        raise SceneError(f"cannot read {p}: {exc.strerror or exc}") from None
    try:
        data = json.loads(text)
    except json.JSONDecodeError as exc:
        raise SceneError(f"{p} is not valid JSON: {exc}") from None
    return Scene.from_dict(data)


def save_scene(scene: Scene, path: str | os.PathLike) -> Path:
    """Write a scene file atomically (a crash leaves the old file or none, never half a file).

    Parameters
    ----------
    scene : Scene
    path : str or os.PathLike

    Returns
    -------
    pathlib.Path
        The path written.
    """
    return write_atomic(path, json.dumps(scene.to_dict(), indent=1) + "\n")


def write_atomic(path: str | os.PathLike, data: str | bytes) -> Path:
    """Write ``data`` to ``path`` through a temporary file in the same folder and a rename."""
    p = Path(path)
    mode = "wb" if isinstance(data, bytes) else "w"
    fd, tmp = tempfile.mkstemp(dir=p.parent if str(p.parent) else ".", prefix=f".{p.name}.",
                               suffix=".tmp")
    try:
        with os.fdopen(fd, mode) as fh:
            fh.write(data)
        umask = os.umask(0)
        os.umask(umask)
        os.chmod(tmp, 0o666 & ~umask)  # mkstemp makes it private; give it the usual mode
        os.replace(tmp, p)
    except BaseException:
        try:
            os.unlink(tmp)
        except OSError:
            pass
        raise
    return p
