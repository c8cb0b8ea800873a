"""How good a segmentation is: each true body's best-matching predicted region and the mean IoU
(``benchmarks/segmentation_quality.py`` and the tests score :func:`segment_depth` with them).
"""

from __future__ import annotations

import math

import numpy as np


def _check_pair(pred: np.ndarray, truth: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    p = np.asarray(pred)
    t = np.asarray(truth)
    if p.shape != t.shape or p.ndim != 2:
        raise ValueError(f"pred and truth must be 2-D label images of the same shape, got "
                         f"{p.shape} and {t.shape}")
    for name, a in (("pred", p), ("truth", t)):
        if a.dtype.kind not in "iub":
            raise ValueError(f"{name} must hold integer labels, got dtype {a.dtype}")
        if a.size and a.min() < 0:
            raise ValueError(f"{name} labels must be >= 0")
    return p.astype(np.int64, copy=False), t.astype(np.int64, copy=False)


def match_labels(pred: np.ndarray, truth: np.ndarray, min_pixels: int = 20,
                 ) -> dict[int, tuple[int, float]]:
    """For every body visible in the ground truth, the predicted region that fits it best.

    Parameters
    ----------
    pred : numpy.ndarray
        ``(h, w)`` predicted labels, 0 = background.
    truth : numpy.ndarray
        ``(h, w)`` ground-truth body ids, 0 = shelf.
    min_pixels : int, default 20
        A body counts as visible when it has at least this many pixels in ``truth``.

    Returns
    -------
    dict
        ``{body id: (predicted label, IoU)}``, the predicted region (label > 0) of highest IoU
        with the body; ``(0, 0.0)`` when no region overlaps it. Several bodies may match the
        same region (that region then scores low against each of them).
    """
    p, t = _check_pair(pred, truth)
    np_, nt = int(p.max(initial=0)) + 1, int(t.max(initial=0)) + 1
    inter = np.bincount((t * np_ + p).ravel(), minlength=nt * np_).reshape(nt, np_)
    t_area = inter.sum(axis=1)
    p_area = inter.sum(axis=0)
    out: dict[int, tuple[int, float]] = {}
    for body in range(1, nt):
        if t_area[body] < min_pixels:
            continue
        row = inter[body, 1:]
        if row.size == 0 or row.max() == 0:
            out[body] = (0, 0.0)
            continue
        iou = row / (t_area[body] + p_area[1:] - row)
        k = int(np.argmax(iou))
        out[body] = (k + 1, float(iou[k]))
    return out


def segmentation_iou(pred: np.ndarray, truth: np.ndarray, min_pixels: int = 20,
                     ) -> tuple[float, dict[int, float]]:
    """Mean IoU over the visible bodies of the best-matching predicted region.

    Parameters
    ----------
    pred, truth, min_pixels
        As :func:`match_labels`.

    Returns
    -------
    mean_iou : float
        Mean over visible bodies; NaN when no body is visible.
    per_body : dict
        ``{body id: IoU}``.
    """
    per_body = {body: iou for body, (_, iou) in match_labels(pred, truth, min_pixels).items()}
    mean = float(np.mean(list(per_body.values()))) if per_body else math.nan
    return mean, per_body


