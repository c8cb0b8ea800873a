"""Learned occupancy: the network of :mod:`laxray.learn.model` as a perception.

:class:`LearnedOccupancy` maps depth images, target masks and the target size to ``p_t`` in
batches; :class:`LearnedPerception` fuses it over time with the paper's min-fusion (a network
gives no pose set to intersect). The network's peak-1 estimate is cut to zero below
:data:`FLOOR` of its peak before normalising, so that places it rules out carry no mass (as
in the exact distribution, whose support DER-n's entropy measures). Pixels that show the bare
shelf at its own depth (:func:`~laxray.perception.occupancy.bare_shelf_pixels`, computed from
the image alone) are zeroed too, as in exact occupancy: the network was trained on pose counts
that are not zeroed there (``docs/perception.md``).

torch is imported only when a network is loaded; without it the error says how to install it.
The shipped weights are ``laxray/learn/weights/occupancy.pt`` (see ``docs/perception.md`` for
the command that made them and their figures).
"""

from __future__ import annotations

import multiprocessing
import os
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from ..observation import Observation
from .belief import Belief, check_observation, fuse_min
from .occupancy import ExactOccupancy, bare_shelf_pixels, normalise

#: The weights shipped with laxray.
DEFAULT_WEIGHTS = Path(__file__).resolve().parent.parent / "learn" / "weights" / "occupancy.pt"
#: Share of the peak below which the network's estimate counts as "not here".
FLOOR = 0.02
#: Tolerance of the bare-shelf test, metres: exact occupancy's ``depth_tol``.
BARE_TOL = ExactOccupancy.depth_tol

_MODELS: dict[str, tuple[Any, Any, dict[str, Any]]] = {}


def _load(path: Path) -> tuple[Any, Any, dict[str, Any]]:
    from ..learn.model import load

    key = str(path.resolve())
    st = path.stat() if path.exists() else None
    key += f"|{st.st_mtime_ns}|{st.st_size}" if st else ""
    hit = _MODELS.get(key)
    if hit is None:
        hit = _MODELS[key] = load(path)
    return hit


class LearnedOccupancy:
    """The occupancy network as a function of depth, target mask and target size.

    Parameters
    ----------
    weights : str or os.PathLike, optional
        Weights file (default :data:`DEFAULT_WEIGHTS`).
    batch_size : int
        Images per forward pass.

    Raises
    ------
    laxray.learn.TorchMissing
        When torch is not installed.
    laxray.learn.model.WeightsError
        When the weights file is missing, corrupt or for another network.
    """

    def __init__(self, weights: str | os.PathLike | None = None, batch_size: int = 16) -> None:
        from ..learn import require_torch

        self.torch = require_torch()
        if multiprocessing.current_process().name != "MainProcess":
            self.torch.set_num_threads(1)  # one process per core already
        self.weights = Path(weights) if weights is not None else DEFAULT_WEIGHTS
        self.model, self.norm, self.meta = _load(self.weights)
        self.batch_size = int(batch_size)

    def maps(self, depth: np.ndarray, mask: np.ndarray, target_size: Any) -> np.ndarray:
        """Peak-1 occupancy estimates, ``(n, h, w)``, for ``(n, h, w)`` depth (metres, NaN =
        no reading) and masks."""
        from ..learn.model import encode, predict

        return predict(self.model, encode(depth, mask, target_size, self.norm), self.batch_size)

    def distributions(self, depth: np.ndarray, mask: np.ndarray, target_size: Any,
                      exclude: np.ndarray | None = None) -> np.ndarray:
        """``p_t`` for each image: the estimate, zero on ``exclude`` (``(n, h, w)`` bool, e.g.
        the bare shelf), cut below :data:`FLOOR` of its peak and normalised to sum 1."""
        m = self.maps(depth, mask, target_size).astype(np.float64)
        if exclude is not None:
            m[np.asarray(exclude, dtype=bool)] = 0.0
        peak = m.reshape(len(m), -1).max(axis=1)
        m[m < FLOOR * peak[:, None, None]] = 0.0
        return np.stack([normalise(p) for p in m]) if len(m) else m

    def __call__(self, obs: Observation, bare_shelf: bool = True,
                 depth_tol: float = BARE_TOL) -> np.ndarray:
        """The normalised 2D occupancy ``p_t`` of one observation (zero on the bare shelf
        unless ``bare_shelf`` is off)."""
        bare = bare_shelf_pixels(obs.depth, obs.camera, obs.shelf, depth_tol,
                                 obs.target_mask)[None] if bare_shelf else None
        return self.distributions(obs.depth[None], obs.target_mask[None], obs.target_size,
                                  bare)[0]


@dataclass
class LearnedPerception:
    """Learned occupancy with the paper's min-fusion.

    Parameters
    ----------
    weights : str or os.PathLike, optional
        Weights file (default: the shipped network).
    allow_missing : bool
        Accept NaN depth pixels (no reading); the network sees them as "no reading".
    bare_shelf : bool
        Zero the network's output on pixels that show the bare shelf at its own depth
        (within ``depth_tol``), as exact occupancy does.
    depth_tol : float
        Tolerance of that test, metres (exact occupancy's ``depth_tol``).
    """

    weights: str | os.PathLike | None = None
    allow_missing: bool = False
    bare_shelf: bool = True
    depth_tol: float = BARE_TOL
    fusion: str = field(default="min", init=False)
    name = "learned"

    def __post_init__(self) -> None:
        self.occupancy = LearnedOccupancy(self.weights)

    def update(self, obs: Observation, prior: Belief | None = None,
               depth: np.ndarray | None = None, target_mask: np.ndarray | None = None,
               target_visible: bool | None = None) -> Belief:
        """Fuse an observation (or a predicted depth image and mask) into ``prior``."""
        predicted = depth is not None
        if not predicted:
            check_observation(obs, target_visible, self.allow_missing)
        d = obs.depth if depth is None else depth
        m = obs.target_mask if target_mask is None else target_mask
        p = self.occupancy.distributions(d[None], m[None], obs.target_size,
                                         self._bare([obs], d[None], m[None]))[0]
        return self._fuse(p, prior, predicted)

    def _bare(self, observations: list[Observation], depth: np.ndarray, mask: np.ndarray,
              ) -> np.ndarray | None:
        if not self.bare_shelf:
            return None
        return np.stack([bare_shelf_pixels(d, o.camera, o.shelf, self.depth_tol, m)
                         for o, d, m in zip(observations, depth, mask, strict=True)])

    def update_many(self, observations: list[Observation], prior: Belief | None,
                    ) -> list[Belief]:
        """Fuse each of several *predicted* observations into the same ``prior``, with one
        batched pass of the network."""
        if not observations:
            return []
        depth = np.stack([o.depth for o in observations])
        mask = np.stack([o.target_mask for o in observations])
        ps = self.occupancy.distributions(depth, mask, observations[0].target_size,
                                          self._bare(observations, depth, mask))
        return [self._fuse(p, prior, True) for p in ps]

    def _fuse(self, p: np.ndarray, prior: Belief | None, predicted: bool) -> Belief:
        step = 1 if prior is None else prior.step + 1
        fused = fuse_min(p, None if prior is None else prior.fused, fallback=not predicted)
        return Belief.from_fused(p, fused, None, "min", step)
