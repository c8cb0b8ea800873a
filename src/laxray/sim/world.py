"""Worlds: who executes a push and judges it (DESIGN.md, "Worlds").

A search runs against a :class:`World`: reset from a :class:`~laxray.scene.Scene`, render an
:class:`~laxray.observation.Observation` from the world's own state, execute a push as the
blade's motion (:mod:`laxray.motion`, the waypoints a robot gets from ``laxray plan``) and
report the truth, for scoring only. ``foss`` (:class:`FossWorld`) is the first-order world the
policies also plan with; ``mujoco`` (:mod:`laxray.sim.mujoco`) is contact physics with
friction, a force-limited blade and MuJoCo's own renderer.

Policies and perception never import this module: the search loop does.
"""

from __future__ import annotations

from abc import ABC, abstractmethod
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any

from ..motion import BladePath
from ..observation import Observation
from ..render import render, visible_fraction
from ..scene import Scene
from .physics import STOP_REFUSED, Blade, push

#: Why a push ended: FOSS's reasons, and ``force`` (the blade's force limit stopped it).
STOP_FORCE = "force"


@dataclass(frozen=True)
class Outcome:
    """What a push did, for the record and the scorer (never for the policy).

    Attributes
    ----------
    distance : float
        How far the blade travelled along the push.
    moved : tuple of int
        Ids of the bodies that moved (in a physical world: by >= 5 mm or >= 2 degrees).
    stopped_by : str
        ``completed``, ``wall``, ``target``, ``refused`` or ``force``.
    detail : str
        Why a push was refused or stopped, in words.
    shift : dict of int to float
        Planar displacement of each moved body, metres.
    drift : dict of int to float
        Displacement of each moved body along the shelf's depth (y), metres.
    turn : dict of int to float
        Yaw change of each moved body, radians (counter-clockwise seen from above).
    toppled : tuple of int
        Bodies that no longer stand upright.
    target_shift : float
        How far the target moved, metres (always 0 in FOSS).
    """

    distance: float
    moved: tuple[int, ...]
    stopped_by: str
    detail: str = ""
    shift: dict[int, float] = field(default_factory=dict)
    drift: dict[int, float] = field(default_factory=dict)
    turn: dict[int, float] = field(default_factory=dict)
    toppled: tuple[int, ...] = ()
    target_shift: float = 0.0

    @property
    def refused(self) -> bool:
        """True when the blade could not be placed and nothing happened."""
        return self.stopped_by == STOP_REFUSED

    def to_dict(self) -> dict[str, Any]:
        """JSON-friendly form (body ids as strings in the per-body maps)."""
        return {"distance": self.distance, "moved": list(self.moved),
                "stopped_by": self.stopped_by, "detail": self.detail,
                "shift": {str(k): v for k, v in self.shift.items()},
                "drift": {str(k): v for k, v in self.drift.items()},
                "turn": {str(k): v for k, v in self.turn.items()},
                "toppled": list(self.toppled), "target_shift": self.target_shift}


@dataclass(frozen=True)
class Truth:
    """The world's ground truth, for the scorer only.

    Attributes
    ----------
    visible_fraction : float
        Share of the target's pixels the camera sees (success is >= 0.9 by default).
    scene : Scene
        The bodies where the world has them now (in a physical world: planar pose and yaw of
        each body; a toppled body keeps its footprint at its new position).
    """

    visible_fraction: float
    scene: Scene


class World(ABC):
    """The world a search runs in.

    Call :meth:`reset` with a scene before anything else; :meth:`observe` renders what the
    camera sees; :meth:`execute` moves the blade along a path; :meth:`truth` is for scoring.
    """

    #: Registry name.
    name = "world"

    @abstractmethod
    def reset(self, scene: Scene, seed: int = 0) -> None:
        """Start from ``scene``; ``seed`` draws whatever the world randomises per episode."""

    @abstractmethod
    def observe(self) -> Observation:
        """A camera frame rendered from the world's state (with the renderer's ground-truth
        amodal mask, which the search loop drops before perception sees it)."""

    @abstractmethod
    def execute(self, path: BladePath) -> Outcome:
        """Move the blade along ``path.waypoints`` (:func:`laxray.motion.blade_path`)."""

    @abstractmethod
    def truth(self) -> Truth:
        """Visible fraction and body poses, for the scorer."""

    def describe(self) -> dict[str, Any]:
        """The world's name and parameters (what an episode record and a folder key hold)."""
        return {"name": self.name}

    def close(self) -> None:
        """Release what the world holds (renderer contexts); nothing by default."""
        return None


class FossWorld(World):
    """FOSS, the first-order shelf simulator, as a world: exact render, first-order pushes.

    Parameters
    ----------
    blade : Blade, optional
        The simulated blade.
    """

    name = "foss"

    def __init__(self, blade: Blade | None = None) -> None:
        self.blade = blade or Blade()
        self._scene: Scene | None = None

    @property
    def scene(self) -> Scene:
        """The current scene."""
        if self._scene is None:
            raise RuntimeError("the world has no scene yet: call reset(scene) first")
        return self._scene

    def reset(self, scene: Scene, seed: int = 0) -> None:
        self._scene = scene

    def observe(self) -> Observation:
        return render(self.scene)

    def execute(self, path: BladePath) -> Outcome:
        # first order: the blade's way in is checked, the push is the insertion -> push move
        scene, result = push(self.scene, None, path.direction, path.distance, blade=self.blade,
                             start=path.start)
        moved = tuple(result.moved)
        before = self.scene
        shift = {}
        for k in moved:
            (x0, y0), (x1, y1) = before.body(k).position, scene.body(k).position
            shift[k] = float(((x1 - x0) ** 2 + (y1 - y0) ** 2) ** 0.5)
        self._scene = scene
        return Outcome(result.distance, moved, result.stopped_by, result.detail, shift,
                       {k: 0.0 for k in moved}, {k: 0.0 for k in moved})

    def truth(self) -> Truth:
        return Truth(visible_fraction(self.scene), self.scene)


#: The worlds by name, each an entry point ``module:class`` imported only when asked for (so
#: that FOSS needs no MuJoCo, and no world module imports another).
_ENTRY_POINTS = {"foss": "laxray.sim.world:FossWorld",
                 "mujoco": "laxray.sim.mujoco:MujocoWorld"}
WORLDS = tuple(_ENTRY_POINTS)


def _factory(name: str) -> Callable[..., World]:
    import importlib

    module, _, attr = _ENTRY_POINTS[name].partition(":")
    return getattr(importlib.import_module(module), attr)


def world_spec(name: str = "foss", **options: Any) -> str:
    """The canonical text of a world and its options, as episode records and folder keys hold
    it: ``""`` for FOSS, ``"mujoco"``, ``"mujoco:friction=0.3"``,
    ``"mujoco:friction_range=0.15-0.6"`` (options sorted by name; ``None`` ones left out)."""
    key = str(name).lower()
    if key not in _ENTRY_POINTS:
        raise ValueError(f"unknown world {name!r} (known: {', '.join(WORLDS)})")
    items = []
    for k in sorted(options):
        v = options[k]
        if v is None:
            continue
        if isinstance(v, tuple | list):
            v = "-".join(f"{float(x):g}" for x in v)
        elif isinstance(v, float):
            v = f"{v:g}"
        items.append(f"{k}={v}")
    if key == "foss":
        if items:
            raise ValueError(f"the foss world takes no options, got {', '.join(items)}")
        return ""
    return key + (":" + ",".join(items) if items else "")


def parse_world_spec(spec: str) -> tuple[str, dict[str, Any]]:
    """The inverse of :func:`world_spec`: ``(name, options)``."""
    if not spec:
        return "foss", {}
    name, _, rest = spec.partition(":")
    options: dict[str, Any] = {}
    for item in filter(None, rest.split(",")):
        k, _, v = item.partition("=")
        parts = v.split("-")
        try:
            nums = [float(p) for p in parts]
        except ValueError:
            options[k] = v
            continue
        options[k] = tuple(nums) if len(nums) > 1 else nums[0]
    return name, options


def make_world(world: str | World = "foss", **options: Any) -> World:
    """A world by name (``foss`` or ``mujoco``, with its options) or by the spec
    :func:`world_spec` writes (``"mujoco:friction=0.3"``; ``""`` is FOSS), or the object
    itself. Options given here add to (and override) a spec's.

    Raises
    ------
    ValueError
        For an unknown name (the message lists the known ones).
    """
    if isinstance(world, World):
        if options:
            raise ValueError("world options are for a world given by name")
        return world
    name, from_spec = parse_world_spec(str(world))
    key = name.lower()
    if key not in _ENTRY_POINTS:
        raise ValueError(f"unknown world {world!r} (known: {', '.join(WORLDS)})")
    return _factory(key)(**{**from_spec, **options})
