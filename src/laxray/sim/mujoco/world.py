"""The MuJoCo world: contact physics with friction and a force-limited blade (DESIGN.md, "Worlds").

An episode starts from a :class:`~laxray.scene.Scene`: the scene becomes an MJCF model
(:mod:`.model`), every body a free rigid body standing on the floor, and the bodies are let
settle under gravity. A push is the blade's path (:func:`laxray.motion.blade_path`):

1. home -> pre-insertion, in front of the shelf;
2. pre-insertion -> insertion, along the blade's lane (+y) to the push's start;
3. insertion -> push end, along x: the push, always simulated, force-limited;
4. back along the push, out of the lane, home.

Moves other than the push are made instantly when the volume the blade would sweep is clear of
every body and of the shelf (:meth:`.blade.BladeDriver.clearance`, MuJoCo's own signed
distances): a robot's blade moving through free space touches nothing, and skipping the
simulated time changes nothing but the wall clock. A lane that a body blocks is driven, with
the force limit (the blade may then push the body in, or stop); a lane that runs into the shelf
itself is refused before anything moves. If the blade's safety stop ends a move other than the
push, or a move on the way out, the blade is withdrawn from the shelf (the robot would back off
and an operator would look; here the detail says so). After the blade has left, the bodies are
let come to rest (every body slower than ``settle_speed``, or ``settle_time`` at most) before
the next frame. With ``sleep`` (the default) bodies start asleep exactly where the scene has
them, and a body at rest sleeps (MuJoCo's sleeping islands) until something awake touches it:
only what a push sets moving costs simulation time. Rendering reads positions only, so frames
never change what a push does; the same scene, seed and paths give the same outcomes, bit for
bit, on one machine and MuJoCo version.

Units: metres, radians, seconds, kilograms, newtons; shelf frame. What is modelled and what is
not: see :mod:`.model` (geometry, contacts) and :mod:`.blade` (the servo and its safety stop).
"""

from __future__ import annotations

import math
from dataclasses import replace
from typing import Any

import numpy as np

from ...motion import DEFAULT_STANDOFF, BladePath
from ...observation import Observation
from ...render import target_size
from ...scene import Scene
from ..physics import STOP_COMPLETED, STOP_REFUSED, Blade
from ..world import STOP_FORCE, Outcome, Truth, World
from .blade import CLEAR_TOLERANCE, BladeDriver
from .model import build
from .params import MujocoParams
from .render import SceneRenderer, probe
from .runtime import require_mujoco

#: A body moved when it was displaced this far (metres) ...
MOVED_SHIFT = 5e-3
#: ... or turned this much (radians; the angle of its whole rotation, not only about z).
MOVED_TURN = math.radians(2.0)
#: A body toppled when its up axis tilts more than this, radians.
TOPPLE_TILT = math.radians(30.0)
#: Steps between two rest checks while settling.
_SETTLE_CHECK = 5

_BAD_WARNINGS = ("mjWARN_BADQACC", "mjWARN_BADQPOS", "mjWARN_BADQVEL", "mjWARN_CONTACTFULL",
                 "mjWARN_CNSTRFULL", "mjWARN_BADCTRL")


def _wrap(a: np.ndarray) -> np.ndarray:
    return (a + np.pi) % (2 * np.pi) - np.pi


class MujocoWorld(World):
    """Shelf scenes in MuJoCo: free bodies with friction, a force-limited blade, MuJoCo's renderer.

    Parameters
    ----------
    friction : float
        Sliding friction between bodies and between a body and the shelf (default 0.3).
    friction_range : tuple of float, optional
        Draw the sliding friction per episode from U(lo, hi), seeded by :meth:`reset`'s seed.
    blade : Blade, optional
        Blade geometry (FOSS's by default).
    **options
        Any other :class:`~laxray.sim.mujoco.params.MujocoParams` field (``blade_friction``,
        ``density``, ``force_limit``, ``speed``, ``timestep`` ...).

    Raises
    ------
    ValueError
        For an unknown option or a bad value (the message names it).
    MujocoUnavailable
        When MuJoCo is not installed or no OpenGL context can be made for its renderer.

    Notes
    -----
    Importing :mod:`laxray.sim.mujoco` sets ``MUJOCO_GL=egl`` unless it is set already.
    """

    name = "mujoco"

    def __init__(self, friction: float = 0.3,
                 friction_range: tuple[float, float] | None = None, *,
                 blade: Blade | None = None, **options: Any) -> None:
        self.params = MujocoParams.from_options(friction=friction, friction_range=friction_range,
                                                **options)
        self.blade = blade or Blade()
        self._mj = require_mujoco()
        probe(self._mj)  # fail here, not in the first reset(), where no GL works
        self._scene: Scene | None = None
        self._model: Any = None
        self._data: Any = None
        self._renderer: Any = None
        self._frame: Any = None
        self._friction = self.params.friction
        self._seed = 0

    # -- episode ----------------------------------------------------------------------------
    def reset(self, scene: Scene, seed: int = 0) -> None:
        p = self.params
        if p.friction_range is not None:
            lo, hi = p.friction_range
            self._friction = float(np.random.default_rng(seed).uniform(lo, hi))
        else:
            self._friction = p.friction
        self._seed = seed
        self.close()
        mj = self._mj
        self._model, self._layout = build(mj, scene, p, self._friction, self.blade)
        self._data = mj.MjData(self._model)
        lay = self._layout
        self._qadr = np.array(lay.qpos_adr)
        self._dadr = np.array(lay.dof_adr)
        self._vel_idx = (self._dadr[:, None] + np.arange(6)).ravel()
        self._driver = BladeDriver(mj, self._model, self._data, lay, p, self.blade)
        self._driver.place(np.array([0.0, -DEFAULT_STANDOFF]))
        mj.mj_forward(self._model, self._data)
        self._scene = scene
        self._initial = self._poses()
        self._frame = None
        self._renderer = SceneRenderer(mj, self._model, lay, scene.camera, scene.target_id)
        self._settle()
        self._check("settling the new scene")

    @property
    def scene(self) -> Scene:
        """The scene the episode started from."""
        if self._scene is None:
            raise RuntimeError("the world has no scene yet: call reset(scene) first")
        return self._scene

    @property
    def friction(self) -> float:
        """This episode's sliding friction."""
        return self._friction

    # -- state ------------------------------------------------------------------------------
    def _poses(self) -> dict[str, np.ndarray]:
        d, lay = self._data, self._layout
        xmat = d.xmat[list(lay.mj_bodies)].reshape(-1, 3, 3)
        return {"xy": d.xpos[list(lay.mj_bodies), :2].copy(), "rot": xmat.copy(),
                "yaw": np.arctan2(xmat[:, 1, 0], xmat[:, 0, 0]),
                "tilt": np.arccos(np.clip(xmat[:, 2, 2], -1.0, 1.0))}

    def _settle(self) -> int:
        mj, m, d, p = self._mj, self._model, self._data, self.params
        steps = 0
        cap = math.ceil(p.settle_time / m.opt.timestep)
        idx = self._vel_idx
        while steps < cap:
            for _ in range(_SETTLE_CHECK):
                mj.mj_step(m, d)
            steps += _SETTLE_CHECK
            v = d.qvel[idx].reshape(-1, 6)
            if np.max(np.abs(v)) < p.settle_speed:
                break
        return steps

    def _check(self, doing: str) -> None:
        d = self._data
        bad = [w for w in _BAD_WARNINGS
               if d.warning[getattr(self._mj.mjtWarning, w)].number > 0]
        if bad or not (np.all(np.isfinite(d.qpos)) and np.all(np.isfinite(d.qvel))):
            what = ", ".join(bad) or "a non-finite state"
            raise RuntimeError(f"MuJoCo reported {what} while {doing} (seed {self._seed}); "
                               f"the simulation is not trustworthy: {self.describe()}")

    # -- World ------------------------------------------------------------------------------
    def _render(self) -> Any:
        if self._scene is None:
            raise RuntimeError("the world has no scene yet: call reset(scene) first")
        if self._renderer is None:
            raise RuntimeError("the world is closed: call reset(scene) to start again")
        if self._frame is None:
            # positions only (a pure function of qpos): rendering never changes the dynamics
            self._mj.mj_kinematics(self._model, self._data)
            self._mj.mj_camlight(self._model, self._data)
            self._frame = self._renderer.render(self._data)
        return self._frame

    def observe(self) -> Observation:
        f = self._render()
        scene = self.scene
        return Observation(depth=f.depth, rgb=f.rgb, segmentation=f.segmentation,
                           target_mask=f.segmentation == scene.target_id, camera=scene.camera,
                           shelf=scene.shelf, target_size=target_size(scene),
                           amodal_mask=f.amodal)

    def truth(self) -> Truth:
        f = self._render()
        total = int(f.amodal.sum())
        seen = int(np.count_nonzero(f.segmentation == self.scene.target_id))
        return Truth(seen / total if total else 0.0, self.current_scene())

    def current_scene(self) -> Scene:
        """The bodies where the simulation has them now (planar position and yaw)."""
        scene = self.scene
        now = self._poses()
        turn = _wrap(now["yaw"] - self._initial["yaw"])
        bodies = []
        for i, b in enumerate(scene.bodies):
            x, y = (float(v) for v in now["xy"][i])
            a = float(turn[i])
            if b.kind == "prism":
                c, s = math.cos(a), math.sin(a)
                ox, oy = self._layout.origins[i]
                foot = tuple((x + c * (px - ox) - s * (py - oy), y + s * (px - ox) + c * (py - oy))
                             for px, py in b.footprint)
                bodies.append(replace(b, footprint=foot))
            elif b.kind == "box":
                bodies.append(replace(b, center=(x, y), yaw=b.yaw + a))
            else:
                bodies.append(replace(b, center=(x, y)))
        return scene.with_bodies(bodies)

    def execute(self, path: BladePath) -> Outcome:
        if self._scene is None:
            raise RuntimeError("the world has no scene yet: call reset(scene) first")
        (sx, sy), direction, distance = path.start, path.direction, path.distance
        pts = {w.name: np.asarray(w.point, dtype=float) for w in path.waypoints}
        drv = self._driver
        mid = float(pts["insertion"][2])
        lo, hi = mid - self.blade.height / 2, mid + self.blade.height / 2
        if lo <= 0.0 or hi > self.scene.shelf.height:
            return Outcome(0.0, (), STOP_REFUSED, f"the blade at mid-height {mid:.3f} m would "
                           f"run from z = {lo:.3f} to {hi:.3f} m, outside the shelf's "
                           f"0 to {self.scene.shelf.height:.3f} m above the floor")
        before = self._poses()
        home = drv.tip()
        drv.set_height(mid)
        pre, first, end = (pts[n][:2] for n in ("pre-insertion", "insertion", "push"))
        # 1. to the pre-insertion point, in front of the shelf
        if not drv.is_clear(home, pre):
            return Outcome(0.0, (), STOP_REFUSED, "the way to the pre-insertion point is not "
                           "free")
        drv.place(pre)
        # 2. into the lane
        wall, _ = drv.clearance(pre, first, "shelf")
        if wall <= -CLEAR_TOLERANCE:
            drv.place(home)
            return Outcome(0.0, (), STOP_REFUSED, f"the blade's lane to ({sx:.3f}, {sy:.3f}) m "
                           f"runs into the shelf ({-wall * 1000:.1f} mm deep)")
        dist, geom = drv.clearance(pre, first, "bodies")
        notes: list[str] = []
        stopped_by = STOP_COMPLETED
        travelled = 0.0
        if dist > -CLEAR_TOLERANCE:
            drv.place(first)
            entered = True
        else:
            body = self._body_of(geom)
            move = drv.drive(first)
            entered = move.ended != STOP_FORCE
            if not entered:
                stopped_by = STOP_FORCE
                notes.append(f"body {body} blocked the blade's way in: the force limit "
                             f"({self.params.force_limit:.0f} N) stopped it "
                             f"{np.hypot(*(first - move.end)) * 1000:.0f} mm short of the start")
            else:
                notes.append(f"the blade met body {body} on its way in")
        # 3. the push
        if entered:
            x0 = float(drv.tip()[0])
            move = drv.drive(end)
            sign = -1.0 if direction == "left" else 1.0
            travelled = max(0.0, sign * (float(move.end[0]) - x0))
            if move.ended == STOP_FORCE:
                stopped_by = STOP_FORCE
                notes.append(f"the force limit ({self.params.force_limit:.0f} N) stopped the "
                             f"blade after {travelled * 1000:.0f} mm of {distance * 1000:.0f} mm")
        # 4. out: back along the push, out of the lane, home
        withdrawn = False
        for target in (pts["retract"][:2], pts["back-out"][:2], pts["home"][:2]):
            here = drv.tip()
            if drv.is_clear(here, target):
                drv.place(target)
                continue
            move = drv.drive(target)
            if move.ended == STOP_FORCE:
                withdrawn = True
                drv.place(pts["home"][:2])
                break
        if withdrawn:
            notes.append("the blade could not back out under its force limit and was withdrawn")
        self._settle()
        self._check("executing a push")
        self._frame = None
        return self._outcome(before, travelled, stopped_by, "; ".join(notes))

    def _body_of(self, geom: int | None) -> int | None:
        lay = self._layout
        if geom is None or geom not in lay.mj_geoms:
            return None
        return lay.body_ids[lay.mj_geoms.index(geom)]

    def _outcome(self, before: dict[str, np.ndarray], travelled: float, stopped_by: str,
                 detail: str) -> Outcome:
        after = self._poses()
        ids = self._layout.body_ids
        d = after["xy"] - before["xy"]
        shift = np.hypot(d[:, 0], d[:, 1])
        turn = _wrap(after["yaw"] - before["yaw"])
        # the whole rotation between before and after (a body tipping over turns too)
        cos = (np.einsum("nji,nji->n", before["rot"], after["rot"]) - 1.0) / 2.0
        rotated = np.arccos(np.clip(cos, -1.0, 1.0))
        moved = [i for i in range(len(ids))
                 if shift[i] >= MOVED_SHIFT or rotated[i] >= MOVED_TURN]
        toppled = tuple(ids[i] for i in range(len(ids)) if after["tilt"][i] > TOPPLE_TILT)
        t = self._layout.index(self.scene.target_id)
        return Outcome(travelled, tuple(ids[i] for i in moved), stopped_by, detail,
                       {ids[i]: float(shift[i]) for i in moved},
                       {ids[i]: float(d[i, 1]) for i in moved},
                       {ids[i]: float(turn[i]) for i in moved},
                       toppled, float(shift[t]))

    def describe(self) -> dict[str, Any]:
        d: dict[str, Any] = {"name": self.name, **self.params.to_dict()}
        d["friction"] = self._friction
        d["blade"] = {"thickness": self.blade.thickness, "height": self.blade.height,
                      "z": self.blade.z}
        d["mujoco"] = self._mj.__version__
        return d

    def close(self) -> None:
        if self._renderer is not None:
            self._renderer.close()
            self._renderer = None
        self._frame = None
