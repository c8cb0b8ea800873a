"""The environments' observations as Gymnasium data and back, and the discrete action's body
slots.

What :class:`~laxray.envs.shelf.ShelfSearchEnv` returns is what a robot has (depth, RGB,
segmentation, the target's visible mask, the camera and the shelf) as a ``spaces.Dict``;
:func:`observation_from_dict` turns it back into an :class:`~laxray.Observation` for perception
and policies.
"""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any

import numpy as np
from gymnasium import spaces

from ..camera import Camera
from ..observation import Observation
from ..policy.actions import BodyView, body_views
from ..scene import Shelf

#: Push directions, in the order of the action encodings (0 left, 1 right).
DIRECTIONS = ("left", "right")
#: Largest depth the observation space allows, metres (a reading never comes near it).
MAX_DEPTH = 20.0
#: Default number of body slots of the discrete action (every body of a generated scene).
MAX_SLOTS = 30



def observation_space(camera: Camera, occupancy: bool = False) -> spaces.Dict:
    """The Dict space of :func:`observation_to_dict` for images of ``camera``'s size.

    Parameters
    ----------
    camera : Camera
        Gives the image size.
    occupancy : bool
        Include ``"P"``, the fused 1D occupancy over image columns.

    Returns
    -------
    gymnasium.spaces.Dict
    """
    h, w = camera.height, camera.width
    big = np.iinfo(np.int32).max
    items: dict[str, spaces.Space] = {
        "depth": spaces.Box(0.0, MAX_DEPTH, (h, w), np.float32),
        "rgb": spaces.Box(0, 255, (h, w, 3), np.uint8),
        "segmentation": spaces.Box(0, big, (h, w), np.int32),
        "target_mask": spaces.MultiBinary((h, w)),
        "K": spaces.Box(0.0, 1e6, (3, 3), np.float64),
        "camera_to_world": spaces.Box(-1e3, 1e3, (4, 4), np.float64),
        "shelf": spaces.Box(0.0, 1e3, (3,), np.float64),
        "target_size": spaces.Box(0.0, 1e3, (3,), np.float64),
    }
    if occupancy:
        items["P"] = spaces.Box(0.0, 1.0, (w,), np.float32)
    return spaces.Dict(items)


def observation_to_dict(obs: Observation, P: np.ndarray | None = None,  # noqa: N803
                        ) -> dict[str, np.ndarray]:
    """An observation as Gymnasium data (fresh arrays).

    Depth keeps float32 metres; a pixel without a reading (NaN) becomes 0, which no reading
    can be. ``P``, when given, is stored as ``"P"``.

    Parameters
    ----------
    obs : Observation
        Without the ground truth (its amodal mask is not carried).
    P : numpy.ndarray, optional
        ``(w,)`` occupancy over image columns.

    Returns
    -------
    dict of numpy.ndarray
    """
    seg = obs.segmentation
    if seg is None:
        raise ValueError("the environment's observation needs a segmentation")
    out = {
        "depth": np.nan_to_num(obs.depth.astype(np.float32), nan=0.0, posinf=0.0, neginf=0.0),
        "rgb": np.array(obs.rgb, dtype=np.uint8),
        "segmentation": np.array(seg, dtype=np.int32),
        "target_mask": np.array(obs.target_mask, dtype=np.int8),
        "K": np.array(obs.camera.K, dtype=np.float64),
        "camera_to_world": np.array(obs.camera.camera_to_world, dtype=np.float64),
        "shelf": np.array([obs.shelf.width, obs.shelf.depth, obs.shelf.height]),
        "target_size": np.array(obs.target_size, dtype=np.float64),
    }
    if P is not None:
        out["P"] = np.clip(np.asarray(P, dtype=np.float32), 0.0, 1.0)
    return out


def observation_from_dict(data: Mapping[str, Any]) -> Observation:
    """The :class:`~laxray.Observation` of an environment observation.

    The inverse of :func:`observation_to_dict` (depth 0 becomes NaN, no reading); exact, so a
    policy sees what it would see in :func:`laxray.search.search`.

    Parameters
    ----------
    data : mapping
        An observation of :class:`ShelfSearchEnv` (``"P"`` is ignored).

    Returns
    -------
    Observation
    """
    K = np.asarray(data["K"], dtype=float)  # noqa: N806
    depth = np.array(data["depth"], dtype=np.float32)
    depth[depth <= 0] = np.nan
    h, w = depth.shape
    camera = Camera(w, h, float(K[0, 0]), float(K[1, 1]), float(K[0, 2]), float(K[1, 2]),
                    np.asarray(data["camera_to_world"], dtype=float))
    sw, sd, sh = (float(v) for v in np.asarray(data["shelf"]))
    tx, ty, tz = (float(v) for v in np.asarray(data["target_size"]))
    return Observation(depth=depth, rgb=np.asarray(data["rgb"], dtype=np.uint8),
                       segmentation=np.asarray(data["segmentation"], dtype=np.int32),
                       target_mask=np.asarray(data["target_mask"]).astype(bool),
                       camera=camera, shelf=Shelf(sw, sd, sh), target_size=(tx, ty, tz))


def slot_labels(obs: Observation, max_slots: int = MAX_SLOTS,
                views: list[BodyView] | None = None) -> np.ndarray:
    """The segmentation label in each body slot of the discrete action.

    Slots hold the visible occluders (as :func:`~laxray.policy.actions.body_views` finds them)
    from left to right by the mean image column of their pixels (ties by label); empty slots
    hold 0. Bodies beyond ``max_slots`` get none.

    Parameters
    ----------
    obs : Observation
        With a segmentation.
    max_slots : int
        Number of slots.
    views : list of BodyView, optional
        Precomputed body views of ``obs``.

    Returns
    -------
    numpy.ndarray
        ``(max_slots,)`` int32 labels.
    """
    views = body_views(obs) if views is None else views
    width = obs.shape[1]
    order = sorted(views, key=lambda v: (float(np.mean(v.pixels % width)), v.label))
    out = np.zeros(max_slots, dtype=np.int32)
    for k, v in enumerate(order[:max_slots]):
        out[k] = v.label
    return out
