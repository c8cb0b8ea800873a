"""Seeded random shelf scenes with the paper's body distributions (Section V).

Occluders are cuboids (square base of side U(0.02, 0.10) m, height 0.10 m, random yaw) or
cylinders (radius U(0.02, 0.05) m, height U(0.10, 0.20) m), half of each on average. The target is
a green box, by default the paper's 0.07 m cube, at a uniformly random position and yaw. Bodies do
not overlap and stand at least a blade thickness from the walls and the open front.

The target must start hidden (its visible fraction at most ``max_visible``). Scenes are drawn by
rejection: the target is placed, then occluder layouts are drawn around it until one hides it; if
none does within a number of layouts the target is placed anew. The same seed gives the same
scene in any process on any machine (numpy's PCG64 stream, consumed in a fixed order).
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass, replace

import numpy as np

from ..camera import Camera
from ..render import target_pixels
from ..scene import TARGET_COLOR, Body, Scene, Shelf, default_color
from .physics import Blade

CUBOID_SIDE = (0.02, 0.10)
CUBOID_HEIGHT = 0.10
CYLINDER_RADIUS = (0.02, 0.05)
CYLINDER_HEIGHT = (0.10, 0.20)
TARGET_SIZE = (0.07, 0.07, 0.07)
#: Smallest gap between two generated bodies, metres.
MIN_GAP = 1e-3
#: Occluder layouts :func:`generate_scene` tries around one target pose before it draws another.
LAYOUTS_PER_TARGET = 40


class GenerationError(RuntimeError):
    """No scene met the constraints within the attempt budget."""


def target_size_from_aspect(aspect: str | float, volume: float = 0.07 ** 3,
                            height: float | None = None) -> tuple[float, float, float]:
    """Box target dimensions ``(sx, sy, h)`` for a width:height aspect ratio such as ``"2:1"``.

    The footprint is square in depth (``sy = sx`` for 1:1); ``sx / h`` is the aspect ratio, and
    the box keeps the volume of the paper's 0.07 m cube unless ``height`` is given.
    """
    if isinstance(aspect, str):
        try:
            w, h = (float(p) for p in aspect.split(":"))
        except ValueError:
            raise ValueError(f"target aspect must look like W:H, got {aspect!r}") from None
        ratio = w / h if h > 0 else float("nan")
    else:
        ratio = float(aspect)
    if not (math.isfinite(ratio) and ratio > 0):
        raise ValueError(f"target aspect must be positive, got {aspect!r}")
    if height is None:
        # sx = ratio * h, sy = 0.07 m deep footprint: sx * sy * h = volume
        sy = 0.07
        height = math.sqrt(volume / (ratio * sy))
        return ratio * height, sy, height
    return ratio * height, 0.07, float(height)


@dataclass(frozen=True)
class OccluderSpec:
    """The distribution occluders are drawn from.

    Each occluder is a cylinder with probability ``cylinder_fraction``, else a prism with
    probability ``prism_fraction``, else a cuboid (square-based unless ``cuboid_depth`` says
    otherwise). Ranges are ``(low, high)`` of a
    uniform draw; a range with ``low == high`` is a constant (and draws nothing, so the paper's
    scenes stay the same for the same seed).

    Attributes
    ----------
    cuboid_side, cuboid_height : tuple of float
        Base side and height of cuboids, metres.
    cuboid_depth : tuple of float
        A cuboid's other base side as a multiple of ``cuboid_side`` (``(1, 1)``: square).
    cylinder_radius, cylinder_height : tuple of float
        Radius and height of cylinders, metres.
    prism_radius, prism_height : tuple of float
        Circumradius and height of prisms, metres.
    prism_vertices : tuple of int
        Fewest and most footprint vertices of a prism (a convex polygon).
    cylinder_fraction, prism_fraction : float
        Share of cylinders, and share of prisms among the rest.
    """

    cuboid_side: tuple[float, float] = CUBOID_SIDE
    cuboid_height: tuple[float, float] = (CUBOID_HEIGHT, CUBOID_HEIGHT)
    cuboid_depth: tuple[float, float] = (1.0, 1.0)
    cylinder_radius: tuple[float, float] = CYLINDER_RADIUS
    cylinder_height: tuple[float, float] = CYLINDER_HEIGHT
    prism_radius: tuple[float, float] = (0.03, 0.06)
    prism_height: tuple[float, float] = (0.10, 0.20)
    prism_vertices: tuple[int, int] = (3, 6)
    cylinder_fraction: float = 0.5
    prism_fraction: float = 0.0

    def __post_init__(self) -> None:
        for name in ("cuboid_side", "cuboid_height", "cuboid_depth", "cylinder_radius",
                     "cylinder_height", "prism_radius", "prism_height"):
            lo, hi = getattr(self, name)
            if not 0 < lo <= hi:
                raise ValueError(f"{name} must be a range 0 < low <= high, got {(lo, hi)}")
        lo, hi = self.prism_vertices
        if not 3 <= lo <= hi:
            raise ValueError(f"prism_vertices must be a range 3 <= low <= high, got {(lo, hi)}")
        for name in ("cylinder_fraction", "prism_fraction"):
            if not 0.0 <= getattr(self, name) <= 1.0:
                raise ValueError(f"{name} must be in [0, 1], got {getattr(self, name)}")


#: The paper's occluders (Section V): half cylinders, half cuboids of height 0.10 m.
PAPER_OCCLUDERS = OccluderSpec()
#: A distribution the paper's never produces, for held-out tests of learned perception:
#: prisms, and cuboids and cylinders taller and wider than the paper's.
HELD_OUT_OCCLUDERS = OccluderSpec(cuboid_side=(0.04, 0.12), cuboid_height=(0.12, 0.25),
                                  cylinder_radius=(0.03, 0.06), cylinder_height=(0.15, 0.30),
                                  cylinder_fraction=0.35, prism_fraction=0.5)
#: For training the learned models on bodies that reach further back than they are wide: the
#: paper's, with cuboids whose base sides differ by up to 2.5 times (none of the held-out
#: set's prisms, heights or sizes, which stay a test).
DEEP_OCCLUDERS = OccluderSpec(cuboid_depth=(0.4, 2.5))
#: Named distributions (``laxray scene --occluder-set``).
OCCLUDER_SETS = {"paper": PAPER_OCCLUDERS, "held-out": HELD_OUT_OCCLUDERS,
                 "deep": DEEP_OCCLUDERS}


def _uniform(rng: np.random.Generator, lo_hi: tuple[float, float]) -> float:
    lo, hi = lo_hi
    return float(lo) if lo == hi else float(rng.uniform(lo, hi))


def _random_occluder(rng: np.random.Generator, body_id: int, spec: OccluderSpec,
                     ) -> tuple[str, dict]:
    if rng.random() < spec.cylinder_fraction:
        r = rng.uniform(*spec.cylinder_radius)
        h = rng.uniform(*spec.cylinder_height)
        return "cylinder", {"radius": r, "height": h}
    if spec.prism_fraction > 0 and rng.random() < spec.prism_fraction:
        radius = rng.uniform(*spec.prism_radius)
        n = int(rng.integers(spec.prism_vertices[0], spec.prism_vertices[1] + 1))
        # vertices on a circle at increasing angles, none more than half a turn apart: convex
        gaps = rng.uniform(0.5, 1.5, n)
        angles = np.cumsum(gaps / gaps.sum() * 2 * math.pi) + rng.uniform(0, 2 * math.pi)
        pts = tuple((float(radius * math.cos(a)), float(radius * math.sin(a))) for a in angles)
        return "prism", {"local": pts, "height": _uniform(rng, spec.prism_height)}
    s = rng.uniform(*spec.cuboid_side)
    yaw = rng.uniform(0.0, math.pi / 2)
    height = _uniform(rng, spec.cuboid_height)
    return "box", {"size": (s, s * _uniform(rng, spec.cuboid_depth)), "yaw": yaw,
                   "height": height}


def _half_extent(kind: str, p: dict) -> tuple[float, float]:
    if kind == "cylinder":
        return p["radius"], p["radius"]
    if kind == "prism":
        return (max(abs(x) for x, _ in p["local"]), max(abs(y) for _, y in p["local"]))
    sx, sy = p["size"]
    c, s = abs(math.cos(p["yaw"])), abs(math.sin(p["yaw"]))
    return 0.5 * (sx * c + sy * s), 0.5 * (sx * s + sy * c)


def _place(rng: np.random.Generator, shelf: Shelf, margin: float, kind: str, p: dict,
           body_id: int, color: tuple[int, int, int], others: Sequence[Body],
           tries: int) -> Body | None:
    ex, ey = _half_extent(kind, p)
    hw = shelf.width / 2
    xlo, xhi = -hw + margin + ex, hw - margin - ex
    ylo, yhi = margin + ey, shelf.depth - margin - ey
    if xlo > xhi or ylo > yhi:
        return None
    for _ in range(tries):
        center = (float(rng.uniform(xlo, xhi)), float(rng.uniform(ylo, yhi)))
        if kind == "prism":
            foot = tuple((center[0] + x, center[1] + y) for x, y in p["local"])
            body = Body(body_id, kind, float(p["height"]), footprint=foot, color=color)
        else:
            body = Body(body_id, kind, float(p["height"]), center=center, color=color,
                        size=p.get("size"), yaw=float(p.get("yaw", 0.0)),
                        radius=p.get("radius"))
        ok = True
        bx0, by0, bx1, by1 = body.shape.bounds
        for o in others:
            ox0, oy0, ox1, oy1 = o.shape.bounds
            if (bx1 + MIN_GAP < ox0 or ox1 + MIN_GAP < bx0 or by1 + MIN_GAP < oy0
                    or oy1 + MIN_GAP < by0):
                continue
            if body.shape.gap(o.shape) < MIN_GAP:
                ok = False
                break
        if ok:
            return body
    return None


def occluder_layout(rng: np.random.Generator, shelf: Shelf, margin: float,
                    spec: OccluderSpec, target: Body, n: int) -> tuple[Body, ...] | None:
    """One try of :func:`generate_scene` at placing ``n`` occluders of ``spec`` around
    ``target`` (ids 1 to ``n``, each kept ``margin`` from the walls and :data:`MIN_GAP` from
    the bodies before it): the bodies with the target, by id, or None when one found no place.
    """
    bodies: list[Body] = [target]
    for i in range(1, n + 1):
        kind, p = _random_occluder(rng, i, spec)
        b = _place(rng, shelf, margin, kind, p, i, default_color(i), bodies, 50)
        if b is None:
            return None
        bodies.append(b)
    return tuple(sorted(bodies, key=lambda b: b.id))


def generate_scene(n_occluders: int, seed: int | np.random.SeedSequence | None = 0, *,
                   shelf: Shelf | None = None, camera: Camera | None = None,
                   target_size: tuple[float, float, float] = TARGET_SIZE,
                   target_aspect: str | float | None = None, max_visible: float = 0.0,
                   camera_jitter: bool = False, blade: Blade | None = None,
                   cylinder_fraction: float = 0.5, max_layouts: int = 4000,
                   occluders: OccluderSpec | None = None) -> Scene:
    """Draw a random shelf scene with a hidden target.

    Parameters
    ----------
    n_occluders : int
        Number of bodies besides the target (0 to 30).
    seed : int or numpy.random.SeedSequence, optional
        Same seed, same scene.
    shelf : Shelf, optional
        Interior size; the paper's 0.6 m cube by default.
    camera : Camera, optional
        Default: :meth:`Camera.default` for the shelf.
    target_size : tuple of float
        Target box ``(sx, sy, height)``, metres.
    target_aspect : str or float, optional
        Width:height aspect ratio (e.g. ``"2:1"``) instead of ``target_size``; see
        :func:`target_size_from_aspect`.
    max_visible : float
        Largest visible fraction of the target accepted (0: fully hidden). A scene without
        occluders needs ``max_visible=1``.
    camera_jitter : bool
        Draw a random camera pose around the default (as the paper's 5 camera positions).
    blade : Blade, optional
        Its thickness is the clearance kept from the walls.
    cylinder_fraction : float
        Probability that an occluder is a cylinder (with the paper's distribution).
    max_layouts : int
        Occluder layouts tried in all before giving up.
    occluders : OccluderSpec, optional
        The occluder distribution (default :data:`PAPER_OCCLUDERS` with ``cylinder_fraction``;
        :data:`HELD_OUT_OCCLUDERS` adds prisms and taller, wider bodies).

    Returns
    -------
    Scene
        Validated; ``meta["generator"]`` records the arguments.

    Raises
    ------
    GenerationError
        When no layout hides the target within ``max_layouts`` tries.
    """
    if isinstance(n_occluders, bool) or not isinstance(n_occluders, int | np.integer):
        raise ValueError(f"n_occluders must be an integer, got {n_occluders!r}")
    if not 0 <= n_occluders <= 30:
        raise ValueError(f"n_occluders must be between 0 and 30, got {n_occluders}")
    if not 0.0 <= max_visible <= 1.0:
        raise ValueError(f"max_visible must be in [0, 1], got {max_visible}")
    if n_occluders == 0 and max_visible < 1.0:
        raise ValueError("nothing can hide the target without occluders: "
                         "use max_visible=1 for a scene with no occluders")
    shelf = shelf or Shelf()
    blade = blade or Blade()
    spec = occluders if occluders is not None else replace(
        PAPER_OCCLUDERS, cylinder_fraction=cylinder_fraction)
    rng = np.random.default_rng(seed)
    cam = camera or Camera.default(shelf.width, shelf.depth, shelf.height)
    if camera_jitter:
        hw = shelf.width / 2
        floor = np.array([[-hw, 0, 0], [hw, 0, 0], [-hw, shelf.depth, 0], [hw, shelf.depth, 0]])
        cam = cam.jittered(rng, keep_in_view=floor if cam.sees(floor) else None)
    if target_aspect is not None:
        target_size = target_size_from_aspect(target_aspect)
    tsx, tsy, th = (float(v) for v in target_size)
    if min(tsx, tsy, th) <= 0:
        raise ValueError(f"target size must be positive, got {target_size}")
    margin = blade.thickness
    target_id = n_occluders + 1
    layouts = 0
    while layouts < max_layouts:
        tp = {"size": (tsx, tsy), "yaw": float(rng.uniform(0.0, math.pi)), "height": th}
        target = _place(rng, shelf, margin, "box", tp, target_id, TARGET_COLOR, (), 1)
        if target is None:
            raise GenerationError(f"a {tsx} x {tsy} m target does not fit on the shelf")
        for _ in range(LAYOUTS_PER_TARGET):
            layouts += 1
            ordered = occluder_layout(rng, shelf, margin, spec, target, n_occluders)
            if ordered is not None:
                scene = Scene(shelf, cam, ordered, target_id)
                visible, total = target_pixels(scene)
                if total > 0 and visible <= max_visible * total:
                    meta = {"generator": {
                        "n_occluders": int(n_occluders),
                        "seed": seed if isinstance(seed, int) else None,
                        "max_visible": max_visible, "camera_jitter": camera_jitter,
                        "target_size": [tsx, tsy, th], "layouts_tried": layouts}}
                    return Scene(shelf, cam, ordered, target_id, meta).validate()
            if layouts >= max_layouts:
                break
    raise GenerationError(f"no layout of {n_occluders} occluders hid the target "
                          f"(visible fraction <= {max_visible}) in {max_layouts} tries")
