"""The target's visible fraction over many scenes that differ by moved bodies (for planning).

A planner asks the visible fraction of every scene a push leaves, and a push moves a few bodies
of many. :class:`TargetView` casts the target's rays once (the target never moves) and records
which of them each body of a first scene hides; the fraction of a later scene then needs the
rays of the bodies that moved since, alone. The rays are cast and tested with the kernels
:func:`laxray.render.target_pixels` counts with, so the fractions are the same to the bit.
"""

from __future__ import annotations

from collections.abc import Iterable

import numba as nb
import numpy as np

from .render import _hit, _pixel_box, _target_rays, _visible_rays
from .scene import Scene


@nb.njit(cache=True)
def _hidden(o, w2c, fx, fy, cx, cy, width, height, pu, pv, lam, d, verts, nverts, radii,
            heights, rows):
    """For each body index in ``rows``: which of the target's rays it meets before the target
    (only within the body's pixel box, as the renderer tests it)."""
    out = np.zeros((rows.shape[0], pu.shape[0]), dtype=np.bool_)
    for i in range(rows.shape[0]):
        k = rows[i]
        u0, u1, v0, v1 = _pixel_box(o, w2c, fx, fy, cx, cy, width, height, verts[k],
                                    nverts[k], radii[k], heights[k])
        for p in range(pu.shape[0]):
            u = pu[p]
            v = pv[p]
            if not (u0 <= u < u1 and v0 <= v < v1):
                continue
            t, _, _, _ = _hit(o, d[p, 0], d[p, 1], d[p, 2], verts[k], nverts[k], radii[k],
                              heights[k])
            if t < lam[p]:
                out[i, p] = True
    return out


class TargetView:
    """The target's rays in ``scene``'s camera and which of them each of its bodies hides.

    Parameters
    ----------
    scene : Scene
        The first scene. Later scenes given to :meth:`fraction` have the same bodies in the same
        order, the same target where it was, and the same camera; only bodies named there as
        moved may stand elsewhere.
    """

    def __init__(self, scene: Scene) -> None:
        cam = scene.camera
        pk = scene.packed
        t = scene._index[scene.target_id]
        self._cam = (cam.position, np.ascontiguousarray(cam.world_to_camera), cam.fx, cam.fy,
                     cam.cx, cam.cy, cam.width, cam.height)
        self._rays = _target_rays(cam.position, cam.rotation, self._cam[1], cam.fx, cam.fy,
                                  cam.cx, cam.cy, cam.width, cam.height, pk.verts[t],
                                  pk.nverts[t], pk.radii[t], pk.heights[t])
        self._target = t
        self._others = np.array([k for k in range(len(scene.bodies)) if k != t],
                                dtype=np.int64)
        hidden = np.zeros((len(scene.bodies), len(self._rays[0])), dtype=np.bool_)
        hidden[self._others] = _hidden(*self._cam, *self._rays, pk.verts, pk.nverts, pk.radii,
                                       pk.heights, self._others)
        self._hidden = hidden
        self._count = hidden.sum(axis=0, dtype=np.int64)

    @property
    def total(self) -> int:
        """The target's amodal pixels."""
        return len(self._rays[0])

    def visible(self, scene: Scene, moved: Iterable[int] = ()) -> int:
        """The target's visible pixels in ``scene``, where the bodies at the indices ``moved``
        may have moved since the first scene and no other has."""
        rows = np.array(sorted({int(k) for k in moved} - {self._target}), dtype=np.int64)
        if not len(rows):
            return int(np.count_nonzero(self._count == 0))
        still = self._count - self._hidden[rows].sum(axis=0, dtype=np.int64)
        pk = scene.packed
        return int(_visible_rays(*self._cam, *self._rays, pk.verts, pk.nverts, pk.radii, pk.heights,
                                 rows, still))

    def fraction(self, scene: Scene, moved: Iterable[int] = ()) -> float:
        """:func:`laxray.render.visible_fraction` of ``scene`` (as :meth:`visible`)."""
        total = self.total
        return self.visible(scene, moved) / total if total else 0.0


__all__ = ["TargetView"]
