"""One planning step for a robot loop: a camera frame in, a blade push (and its waypoints) out.

:func:`plan_step` is what ``laxray plan`` runs (``docs/plan.md``). It perceives the frame as the
paper's robot did (depth-discontinuity segmentation and a colour threshold for the target,
:func:`laxray.perception.frame.frame_observation`), fuses the target occupancy with the history
``p'`` of earlier calls (:class:`PlanState`: the target never moves, so the history stays valid
while the camera stays put), lets the policy choose a push, and turns it into the five blade
moves of the paper's Fig. 7 (Section VI-D): from home to a pre-insertion point in front of the
shelf, in to the push's start, the push, back out, and home. The paper backs out from the end of
the push straight to the pre-insertion point; that diagonal crosses space nothing checked, so
here the blade first retraces the push (space it has just swept) and then leaves along the lane
it came in by (which the policy checked to be clear).

Positions are the blade's tip (the edge inside the shelf) at the blade's mid-height, in the shelf
frame, the camera frame (OpenCV axes) and, given the camera's pose in the robot base frame, the
base frame.
"""

from __future__ import annotations

import hashlib
import io
import json
import os
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from ..camera import Camera
from ..motion import DEFAULT_STANDOFF, blade_path
from ..perception.belief import Belief
from ..perception.factory import make_perception
from ..perception.frame import TargetColour, frame_observation
from ..perception.occupancy import ExactOccupancy, pose_table
from ..policy.actions import Action, BladeSpec
from ..policy.base import make_policy
from ..scene import Shelf, write_atomic
from .sensor import PRIMESENSE

__all__ = ["PlanError", "PlanState", "plan_step", "waypoints"]

STATE_VERSION = 2
#: Versions :meth:`PlanState.load` reads (1: the policy's memory was ``last`` and ``blocked``).
READABLE_VERSIONS = (1, 2)
#: The blade the policies plan with (:class:`laxray.policy.actions.BladeSpec` defaults).
DEFAULT_BLADE = BladeSpec()
#: Prefix of the policy's arrays in ``state.npz``.
_POLICY = "policy_"


class PlanError(ValueError):
    """A frame or a state that cannot be planned from; the message names the problem."""


def camera_fingerprint(camera: Camera, shelf: Shelf, target_size: tuple[float, ...]) -> str:
    """What the history depends on: camera (intrinsics and pose), shelf and target size."""
    h = hashlib.sha1(camera.key)
    h.update(np.array([shelf.width, shelf.depth, shelf.height, *target_size]).tobytes())
    return h.hexdigest()


@dataclass
class PlanState:
    """What a robot loop keeps between planning steps.

    Attributes
    ----------
    belief : Belief
        The fused history ``p'`` (with ``p``, the pose set of exact perception, the step).
    fingerprint : str
        :func:`camera_fingerprint` of the frames it was built from.
    perception, policy : str
        What built it.
    policy_meta, policy_arrays : dict
        What the policy carries from one decision to the next
        (:meth:`laxray.policy.base.Policy.episode_state`): for every policy its last push and
        the pushed body's extent (``last``, to notice a push that moved nothing, and not offer
        it again) and the pushes known to fail (``blocked``); for ``reveal`` and ``endgame``
        also the poses that survived every view and the states pushes were made from.
    """

    belief: Belief
    fingerprint: str
    perception: str
    policy: str
    policy_meta: dict[str, Any] = field(default_factory=dict)
    policy_arrays: dict[str, np.ndarray] = field(default_factory=dict)

    def to_bytes(self) -> bytes:
        """The ``state.npz`` form."""
        b = self.belief
        meta = {"version": STATE_VERSION, "fingerprint": self.fingerprint,
                "perception": self.perception, "policy": self.policy, "step": b.step,
                "fusion": b.fusion, "scale": b.scale, "policy_state": self.policy_meta,
                "policy_arrays": sorted(self.policy_arrays)}
        buf = io.BytesIO()
        np.savez_compressed(buf, p=b.p, fused=b.fused,
                            alive=b.alive if b.alive is not None else np.zeros(0, bool),
                            has_alive=np.array(b.alive is not None),
                            meta=np.array(json.dumps(meta)),
                            **{_POLICY + k: np.asarray(v) for k, v in self.policy_arrays.items()})
        return buf.getvalue()

    def save(self, path: str | os.PathLike) -> None:
        """Write the state (through a temporary file and a rename)."""
        write_atomic(path, self.to_bytes())

    @classmethod
    def load(cls, path: str | os.PathLike) -> PlanState:
        """Read a state file; :class:`PlanError` when it is not one."""
        p = Path(path)
        try:
            with np.load(p, allow_pickle=False) as z:
                meta = json.loads(str(z["meta"]))
                alive = z["alive"] if bool(z["has_alive"]) else None
                arrays = z["p"], z["fused"]
                policy_arrays = {k[len(_POLICY):]: z[k] for k in z.files if k.startswith(_POLICY)}
        except OSError as exc:
            raise PlanError(f"state {p}: cannot read it ({exc.strerror or exc})") from None
        except KeyError as exc:
            raise PlanError(f"state {p}: not a laxray plan state (it has no {exc} array); use "
                            "--reset to start over") from None
        except Exception:  # noqa: BLE001 - any damage: a bad zip, pickled objects, bad JSON
            raise PlanError(f"state {p}: not a laxray plan state (a damaged or foreign file); "
                            "use --reset to start over") from None
        if not isinstance(meta, dict) or meta.get("version") not in READABLE_VERSIONS:
            raise PlanError(f"state {p}: unknown state version; use --reset to start over")
        try:
            belief = Belief.from_fused(arrays[0], arrays[1], alive, meta["fusion"], meta["step"],
                                       meta["scale"])
            if meta["version"] == 1:
                policy_meta = {"last": meta["last"], "blocked": meta["blocked"]}
            else:
                policy_meta = meta["policy_state"]
                if set(meta["policy_arrays"]) != set(policy_arrays):
                    raise KeyError("policy_arrays")
            return cls(belief, meta["fingerprint"], meta["perception"], meta["policy"],
                       dict(policy_meta), policy_arrays)
        except (KeyError, TypeError, ValueError):
            raise PlanError(f"state {p}: not a laxray plan state (its contents are incomplete); "
                            "use --reset to start over") from None


def _transform(m: np.ndarray, p: np.ndarray) -> list[float]:
    return [float(v) for v in m[:3, :3] @ p + m[:3, 3]]


def waypoints(action: Action, blade: BladeSpec = DEFAULT_BLADE,
              standoff: float = DEFAULT_STANDOFF,
              home: np.ndarray | None = None) -> list[tuple[str, np.ndarray]]:
    """The blade's moves for a push, in the shelf frame (the paper's Fig. 7).

    Parameters
    ----------
    action : Action
        The push.
    blade : BladeSpec
        Its height sets the height of the points (the blade's mid-height).
    standoff : float
        How far in front of the open face (``y = -standoff``) the blade turns into its lane.
    home : numpy.ndarray, optional
        Home position in the shelf frame (default ``(0, -standoff, mid-height)``).

    Returns
    -------
    list of (str, numpy.ndarray)
        ``pre-insertion`` (in front of the lane), ``insertion`` (the push's start),
        ``push`` (its end), ``retract`` (back to the start), ``back-out`` (the pre-insertion
        point again), ``home``.
    """
    path = blade_path(action.start, action.direction, action.distance,
                      mid_height=blade.z + 0.5 * blade.height, standoff=standoff, home=home)
    return [(w.name, w.point) for w in path.waypoints]


def _visible_estimate(obs, table, mask_pixels: int) -> float | None:
    """Share of the target seen: its mask over the amodal size of the poses still possible."""
    if mask_pixels == 0:
        return 0.0
    keep = ExactOccupancy().consistency(obs, table).keep
    sizes = np.diff(table.start)[keep]
    sizes = sizes[sizes > 0]
    return float(min(1.0, mask_pixels / np.median(sizes))) if len(sizes) else None


def plan_step(depth: np.ndarray, rgb: np.ndarray, camera: Camera, shelf: Shelf,
              target_size: tuple[float, float, float], *, policy: str = "default",
              perception: str = "exact", state: PlanState | None = None,
              base_from_camera: np.ndarray | None = None, noise: float | None = None,
              colour: TargetColour | None = None, target_visible: bool = False,
              success: float = 0.9, blade: BladeSpec = DEFAULT_BLADE,
              standoff: float = DEFAULT_STANDOFF, home: np.ndarray | None = None,
              ) -> tuple[dict[str, Any], PlanState]:
    """Plan one push from one RGB-D frame.

    Parameters
    ----------
    depth : numpy.ndarray
        ``(h, w)`` metres along the optical axis, NaN where no reading.
    rgb : numpy.ndarray
        ``(h, w, 3)`` uint8, registered to the depth.
    camera : Camera
        Intrinsics and the camera's pose in the shelf frame.
    shelf : Shelf
        Interior size.
    target_size : tuple of float
        ``(sx, sy, height)`` of the target, metres.
    policy : str
        A policy name (``default``, i.e. ``endgame``; ``reveal``, ``der-2``, ``dar``, ...).
    perception : str
        ``exact`` or ``learned`` (missing readings count as unknown either way).
    state : PlanState, optional
        The previous call's state; None starts a new search.
    base_from_camera : numpy.ndarray, optional
        ``(4, 4)`` camera-to-robot-base transform; the waypoints are then in the base frame.
    noise : float, optional
        Depth noise at 1 m for segmentation (default the PrimeSense model's,
        :attr:`laxray.robot.sensor.SensorNoise.effective_sigma`).
    colour : TargetColour, optional
        Target colour thresholds (default green).
    target_visible : bool
        The caller knows the target is in view: finding no target colour is then an error.
    success : float
        Estimated visible share of the target at which the search is done (no push).
    blade : BladeSpec
        Sets the waypoints' height (the blade's mid-height); the policies plan with the
        default blade's thickness.
    standoff : float
        Distance in front of the open face where the blade turns into its lane, metres.
    home : numpy.ndarray, optional
        Home position in the shelf frame.

    Returns
    -------
    result : dict
        JSON-friendly: ``status`` (``push``, ``found`` or ``no-push``), ``step``, ``target``,
        ``entropy``, and for a push ``direction``, ``distance``, ``start`` and ``end`` (per
        frame), ``push_axis`` and ``waypoints``.
    state : PlanState
        To pass to the next call.

    Raises
    ------
    PlanError
        A frame that does not match the camera, has no valid depth, shows no target colour
        where it is said to be visible, or a state from another camera, shelf or target.
    """
    ts = tuple(float(v) for v in target_size)
    d = np.asarray(depth)
    c = np.asarray(rgb)
    for name, a, want in (("depth", d, (camera.height, camera.width)),
                          ("colour", c, (camera.height, camera.width, 3))):
        if a.shape != want:
            raise PlanError(f"{name} image is {a.shape[1] if a.ndim > 1 else '?'} x "
                            f"{a.shape[0]} pixels but the camera's intrinsics are for "
                            f"{camera.width} x {camera.height}")
    if not np.any(np.isfinite(d) & (d > 0)):
        raise PlanError("depth image has no valid reading (every pixel is 0 or NaN)")
    sigma = PRIMESENSE.effective_sigma if noise is None else float(noise)
    try:
        obs = frame_observation(d, c, camera, shelf, ts, noise=sigma, colour=colour)
    except ValueError as exc:
        raise PlanError(str(exc)) from None
    n_target = int(obs.target_mask.sum())
    if target_visible and n_target == 0:
        raise PlanError("the target is said to be visible but no pixel has its colour (check "
                        "the colour image and the --hue/--min-saturation/--min-value "
                        "thresholds)")
    fp = camera_fingerprint(camera, shelf, ts)
    if state is not None:
        if state.fingerprint != fp:
            raise PlanError("the state was built with another camera pose, intrinsics, shelf "
                            "or target size; the history is per pixel and no longer applies "
                            "(use --reset to start over)")
        if state.perception != perception:
            raise PlanError(f"the state was built with {state.perception} perception, not "
                            f"{perception} (use --reset to start over)")
    perc = make_perception(perception, allow_missing=True)
    pol = make_policy(policy)
    pol.reset(perc)
    if state is not None:
        if state.policy != pol.name:
            raise PlanError(f"the state was built with the {state.policy} policy, not "
                            f"{pol.name}: its memory of the search is that policy's (use "
                            "--reset to start over)")
        pol.restore_episode(state.policy_meta, state.policy_arrays)
    belief = perc.update(obs, None if state is None else state.belief)
    table = pose_table(camera, shelf, ts)
    estimate = _visible_estimate(obs, table, n_target)
    result: dict[str, Any] = {
        "step": belief.step, "policy": pol.name, "perception": perception,
        "target": {"visible": n_target > 0, "pixels": n_target,
                   "visible_estimate": estimate},
        "entropy": belief.entropy,
    }
    action = None
    if estimate is not None and estimate >= success:
        result["status"] = "found"
    else:
        action = pol.decide(obs, belief)
        result["status"] = "push" if action is not None else "no-push"
    try:
        policy_meta, policy_arrays = pol.episode_state()
    except ValueError as exc:
        raise PlanError(f"policy {pol.name}: {exc}") from None
    new_state = PlanState(belief, fp, perception, pol.name, policy_meta, policy_arrays)
    if action is None:
        return result, new_state
    w2c = np.asarray(camera.world_to_camera)
    frames = {"shelf": np.eye(4), "camera": w2c}
    if base_from_camera is not None:
        frames["base"] = np.asarray(base_from_camera, float) @ w2c
    pts = waypoints(action, blade, standoff, home)
    start, end = pts[1][1], pts[2][1]
    axis = np.array([action.sign, 0.0, 0.0])
    out_frame = "base" if base_from_camera is not None else "shelf"
    result.update(
        direction=action.direction, distance=float(action.distance),
        label=int(action.label),
        start={k: _transform(m, start) for k, m in frames.items()},
        end={k: _transform(m, end) for k, m in frames.items()},
        push_axis={k: [float(v) for v in m[:3, :3] @ axis] for k, m in frames.items()},
        waypoints_frame=out_frame,
        waypoints=[{"name": n, "position": _transform(frames[out_frame], p)} for n, p in pts],
    )
    return result, new_state
