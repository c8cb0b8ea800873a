"""A PrimeSense-like RGB-D sensor model: what a real camera does to a perfect rendered frame.

Off by default everywhere; ``--noise`` in ``laxray render``, ``search`` and ``benchmark`` turns
on :data:`PRIMESENSE` (the defaults of :class:`SensorNoise`). See ``docs/sensor.md``.

A structured-light camera (PrimeSense Carmine, Kinect v1) measures the *disparity* of a
projected infrared dot pattern between a projector and an infrared camera a baseline apart, and
reports depth ``z = f b / d``. Everything below follows from that:

1. **Depth noise growing as z squared.** The disparity estimate is noisy with a roughly
   constant standard deviation, so inverse depth is too: ``1/z`` gets Gaussian noise of
   ``depth_sigma`` (1/m), i.e. a depth standard deviation of ``depth_sigma * z**2`` metres
   (Khoshelham & Elberink 2012).
2. **Quantisation.** Disparity is reported in steps of 1/8 pixel, so inverse depth comes in
   steps of ``inverse_depth_step``: depth steps of ``inverse_depth_step * z**2`` (2.9 mm at
   1 m, 7 cm at 5 m, as Khoshelham & Elberink measured).
3. **Projector shadows.** A surface point the projector cannot light (hidden from it behind a
   nearer edge) has no reading. Computed exactly per image row from the noiseless depth: the
   projector sees the point of pixel ``u`` in its column ``u - fx * baseline / z``; a point is
   in shadow when a nearer point further along the row lands left of it there. With the
   projector on the camera's +x side (``baseline > 0``) shadows fall to the left of objects,
   as in Kinect v1 images.
4. **Edges and grazing surfaces.** Pixels next to a depth jump larger than ``edge_jump``
   (relative) drop out with probability ``edge_dropout``; pixels whose surface is seen at an
   incidence angle above ``graze_start_deg`` drop out with a probability rising linearly to 1
   at ``graze_end_deg``.
5. **Range.** Readings nearer than ``min_range`` or farther than ``max_range`` are missing.
6. **RGB noise.** Gaussian, ``rgb_sigma`` levels of 255 per channel, rounded and clipped.

Missing readings are NaN (REP 118 float encoding; ``laxray.robot.frames_io`` writes them as 0 in a
16-bit PNG). Every random draw comes from the caller's generator, so a seeded generator gives
the same frame.

Not modelled: the spatial correlation of the noise (the sensor's 9 x 9 matching window), lateral
noise of edges, the offset between the RGB and infrared cameras (the frame is taken to be
registered, as ROS ``depth_registered`` gives it), and motion blur.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, fields, replace

import numpy as np

from ..camera import PRIMESENSE_HFOV_DEG, Camera
from ..observation import Observation

__all__ = ["PRIMESENSE", "SensorNoise", "default_intrinsics", "sensor_model"]


def default_intrinsics(width: int, height: int) -> tuple[float, float, float, float]:
    """``(fx, fy, cx, cy)`` of the PrimeSense-like default camera for an image size.

    The 58 degree horizontal field of view of :meth:`laxray.camera.Camera.default`, square
    pixels, principal point at the image centre.
    """
    f = 0.5 * width / math.tan(math.radians(PRIMESENSE_HFOV_DEG / 2))
    return f, f, (width - 1) / 2.0, (height - 1) / 2.0


@dataclass(frozen=True)
class SensorNoise:
    """Parameters of the PrimeSense-like sensor model (defaults: a Carmine 1.09 / Kinect v1).

    Parameters
    ----------
    depth_sigma : float, default 0.0014
        Standard deviation of inverse depth, 1/m: the depth noise at 1 m in metres, growing as
        ``z**2``. Khoshelham & Elberink (2012, Sensors 12(2):1437) measure a random error that
        grows quadratically to 4 cm at 5 m, i.e. 1.6 mm at 1 m; that figure includes the
        quantisation (its standard deviation is ``step / sqrt(12)`` = 0.83 mm at 1 m), so the
        noise before quantisation is ``sqrt(1.6**2 - 0.83**2)`` = 1.4 mm at 1 m.
    inverse_depth_step : float, default 0.00287
        Quantisation step of inverse depth, 1/m: 1/8 pixel of disparity at the Kinect v1 /
        PrimeSense infrared focal length of about 580 pixels and baseline of 7.5 cm,
        ``1 / (8 * 580 * 0.075)``. Gives depth steps of 2.9 mm at 1 m and 7.2 cm at 5 m
        (Khoshelham & Elberink: 7 cm at 5 m). 0 turns quantisation off.
    baseline : float, default 0.075
        Projector offset along the camera's +x axis, metres (7.5 cm in the PrimeSense design,
        Khoshelham & Elberink); the sign says on which side shadows fall. 0: no shadows.
    edge_jump : float, default 0.02
        Relative depth jump between 4-neighbours that makes both an edge pixel.
    edge_dropout : float, default 0.3
        Probability that an edge pixel has no reading. A chosen figure: structured-light
        sensors lose readings along depth edges (Mallick, Das & Majumdar 2014, IEEE Sensors J.
        14(6):1731, review the effect), but no single rate is measured.
    graze_start_deg, graze_end_deg : float, default 70 and 85
        Incidence angles (degrees from the surface normal) between which the dropout
        probability rises from 0 to 1. Nguyen, Izadi & Lovell (2012, 3DIMPVT) measure axial
        noise that is flat up to about 60-70 degrees and grows without bound towards 90; past
        the knee the pattern is too stretched to match.
    dropout : float, default 0.0
        Probability that any other pixel has no reading.
    min_range, max_range : float, default 0.35 and 3.5
        Metres; readings outside are missing (Carmine 1.09 near limit, Carmine 1.08 far limit,
        from the PrimeSense data sheets).
    rgb_sigma : float, default 2.0
        Standard deviation of the colour noise, levels of 255 per channel. An assumed figure
        for a consumer CMOS colour camera in indoor light, not a measurement.
    """

    depth_sigma: float = 0.0014
    inverse_depth_step: float = 0.00287
    baseline: float = 0.075
    edge_jump: float = 0.02
    edge_dropout: float = 0.3
    graze_start_deg: float = 70.0
    graze_end_deg: float = 85.0
    dropout: float = 0.0
    min_range: float = 0.35
    max_range: float = 3.5
    rgb_sigma: float = 2.0

    def __post_init__(self) -> None:
        for f in fields(self):
            v = getattr(self, f.name)
            if isinstance(v, bool) or not isinstance(v, int | float) or not math.isfinite(v):
                raise ValueError(f"sensor {f.name} must be a finite number, got {v!r}")
            object.__setattr__(self, f.name, float(v))
        for name in ("depth_sigma", "inverse_depth_step", "edge_jump", "min_range",
                     "rgb_sigma"):
            if getattr(self, name) < 0:
                raise ValueError(f"sensor {name} must be >= 0, got {getattr(self, name)}")
        for name in ("edge_dropout", "dropout"):
            if not 0.0 <= getattr(self, name) <= 1.0:
                raise ValueError(f"sensor {name} must be in [0, 1], got {getattr(self, name)}")
        if not 0.0 <= self.graze_start_deg < self.graze_end_deg <= 90.0:
            raise ValueError("sensor needs 0 <= graze_start_deg < graze_end_deg <= 90, got "
                             f"{self.graze_start_deg} and {self.graze_end_deg}")
        if self.max_range <= self.min_range:
            raise ValueError(f"sensor max_range ({self.max_range}) must exceed min_range "
                             f"({self.min_range})")

    # -- what perception needs to know ----------------------------------------------------
    @property
    def effective_sigma(self) -> float:
        """Depth standard deviation at 1 m (metres), noise and quantisation together.

        The figure to give :func:`laxray.perception.segment.segment_depth` as ``noise``.
        """
        return math.sqrt(self.depth_sigma**2 + self.inverse_depth_step**2 / 12.0)

    def to_dict(self) -> dict[str, float]:
        """The parameters by name."""
        return {f.name: getattr(self, f.name) for f in fields(self)}

    # -- the model ------------------------------------------------------------------------
    def missing(self, depth: np.ndarray, rng: np.random.Generator,
                camera: Camera | None = None) -> np.ndarray:
        """Pixels without a reading, from the noiseless depth (shadows, edges, grazing, range).

        Parameters
        ----------
        depth : numpy.ndarray
            ``(h, w)`` noiseless depth, metres; NaN already missing.
        rng : numpy.random.Generator
            For the random dropouts.
        camera : Camera, optional
            Intrinsics (default :func:`default_intrinsics` of the image size).

        Returns
        -------
        numpy.ndarray
            ``(h, w)`` bool, True where the sensor gives no reading.
        """
        z = _check_depth(depth)
        h, w = z.shape
        fx, fy, cx, cy = _intrinsics(camera, w, h)
        valid = np.isfinite(z) & (z > 0)
        miss = ~valid | (z < self.min_range) | (z > self.max_range)
        with np.errstate(invalid="ignore"):
            zz = np.where(valid, z, np.nan)
            if self.baseline != 0.0:
                miss |= _shadow(zz, fx * self.baseline)
            if self.edge_dropout > 0.0:
                miss |= _edges(zz, self.edge_jump) & (rng.random(z.shape) < self.edge_dropout)
            p = _graze_probability(zz, fx, fy, cx, cy, self.graze_start_deg,
                                   self.graze_end_deg)
        if self.dropout > 0.0:
            p = np.maximum(p, self.dropout)
        miss |= rng.random(z.shape) < p
        return miss

    def apply(self, depth: np.ndarray, rgb: np.ndarray, rng: np.random.Generator,
              camera: Camera | None = None) -> tuple[np.ndarray, np.ndarray]:
        """A noisy frame from a noiseless one.

        Parameters
        ----------
        depth : numpy.ndarray
            ``(h, w)`` metres along the optical axis, NaN for no reading.
        rgb : numpy.ndarray
            ``(h, w, 3)`` uint8.
        rng : numpy.random.Generator
            Source of every random draw (a seeded one repeats the frame).
        camera : Camera, optional
            Intrinsics for shadows and incidence angles (default
            :func:`default_intrinsics` of the image size); the pose is not used.

        Returns
        -------
        depth : numpy.ndarray
            ``(h, w)`` float32 metres, NaN where the sensor gives no reading.
        rgb : numpy.ndarray
            ``(h, w, 3)`` uint8.
        """
        z = _check_depth(depth)
        colour = np.asarray(rgb)
        if colour.shape != (*z.shape, 3) or colour.dtype != np.uint8:
            raise ValueError(f"rgb must be a uint8 image of shape {(*z.shape, 3)}, got "
                             f"{colour.dtype} {colour.shape}")
        miss = self.missing(z, rng, camera)
        inv = np.zeros(z.shape)
        np.divide(1.0, z, out=inv, where=~miss)
        if self.depth_sigma > 0.0:
            inv = inv + rng.normal(0.0, self.depth_sigma, z.shape)
        if self.inverse_depth_step > 0.0:
            inv = np.round(inv / self.inverse_depth_step) * self.inverse_depth_step
        miss |= inv <= 0.0
        out = np.full(z.shape, np.nan, dtype=np.float32)
        out[~miss] = (1.0 / inv[~miss]).astype(np.float32)
        if self.rgb_sigma > 0.0:
            noisy = colour.astype(np.float64) + rng.normal(0.0, self.rgb_sigma, colour.shape)
            colour = np.clip(np.round(noisy), 0, 255).astype(np.uint8)
        else:
            colour = colour.copy()
        return out, colour

    def apply_to_observation(self, obs: Observation, rng: np.random.Generator,
                             ) -> Observation:
        """The observation with a noisy depth and colour image (its camera's intrinsics).

        The segmentation, target mask and amodal mask are left as they were: they are the
        renderer's ground truth. What a robot would have is the noisy frame segmented from its
        own images: :func:`laxray.perception.frame.robot_view`.
        """
        depth, rgb = self.apply(obs.depth, obs.rgb, rng, obs.camera)
        return replace(obs, depth=depth, rgb=rgb)


#: The noise that ``--noise`` turns on: the defaults of :class:`SensorNoise`.
PRIMESENSE = SensorNoise()


def sensor_model(name: str) -> SensorNoise | None:
    """The sensor model a task or a condition names: None for ``""`` (a noiseless frame),
    :data:`PRIMESENSE` for ``"primesense"``.

    Raises
    ------
    ValueError
        For any other name.
    """
    if not name:
        return None
    if name == "primesense":
        return PRIMESENSE
    raise ValueError(f"unknown sensor model {name!r} (known: primesense)")


# ---------------------------------------------------------------------------------------------
# helpers


def _check_depth(depth: np.ndarray) -> np.ndarray:
    z = np.asarray(depth)
    if z.ndim != 2 or z.dtype.kind != "f":
        raise ValueError(f"depth must be a 2-D float image in metres, got {z.dtype} {z.shape}")
    return z.astype(np.float64)


def _intrinsics(camera: Camera | None, w: int, h: int) -> tuple[float, float, float, float]:
    if camera is None:
        return default_intrinsics(w, h)
    if (camera.width, camera.height) != (w, h):
        raise ValueError(f"depth is {w} x {h} but the camera's image is "
                         f"{camera.width} x {camera.height}")
    return camera.fx, camera.fy, camera.cx, camera.cy


def _shadow(z: np.ndarray, fb: float) -> np.ndarray:
    """Pixels the projector (``fb = fx * baseline`` pixel-metres off along +x) cannot light.

    The projector sees pixel ``u``'s point in its column ``u - fb / z``; with ``fb > 0`` a point
    is hidden from it when some pixel further right (a nearer surface) lands left of it there.
    ``fb < 0`` is the mirror image.
    """
    if fb < 0:
        return _shadow(z[:, ::-1], -fb)[:, ::-1]
    u = np.arange(z.shape[1], dtype=np.float64)
    col = np.where(np.isfinite(z), u - fb / z, np.inf)
    # smallest projector column of every pixel strictly to the right
    right = np.minimum.accumulate(col[:, ::-1], axis=1)[:, ::-1]
    right = np.concatenate([right[:, 1:], np.full((z.shape[0], 1), np.inf)], axis=1)
    return np.isfinite(col) & (right < col - 1e-6)


def _edges(z: np.ndarray, jump: float) -> np.ndarray:
    """Pixels with a 4-neighbour more than ``jump`` (relative) nearer or farther."""
    edge = np.zeros(z.shape, dtype=bool)
    for axis in (0, 1):
        a = np.moveaxis(z, axis, 0)
        e = np.moveaxis(edge, axis, 0)
        rel = np.abs(a[1:] - a[:-1]) / np.fmax(a[1:], a[:-1])
        cut = rel > jump  # False where either is NaN
        e[1:] |= cut
        e[:-1] |= cut
    return edge


def _graze_probability(z: np.ndarray, fx: float, fy: float, cx: float, cy: float,
                       start_deg: float, end_deg: float) -> np.ndarray:
    """Dropout probability from the incidence angle, rising linearly from start to end.

    The surface normal comes from the back-projected points, each tangent from the one-sided
    difference with the smaller depth change (so that it does not straddle an edge).
    """
    h, w = z.shape
    a = (np.arange(w) - cx) / fx
    b = (np.arange(h) - cy) / fy
    pts = np.stack([z * a[None, :], z * b[:, None], z], axis=-1)

    def tangent(axis: int) -> np.ndarray:
        d = np.diff(pts, axis=axis)
        pad = [(0, 0)] * 3
        fwd = np.pad(d, [(0, 1) if i == axis else p for i, p in enumerate(pad)],
                     constant_values=np.nan)
        bwd = np.pad(d, [(1, 0) if i == axis else p for i, p in enumerate(pad)],
                     constant_values=np.nan)
        use_bwd = ~(np.abs(fwd[..., 2]) <= np.abs(bwd[..., 2]))
        t = np.where(use_bwd[..., None], bwd, fwd)
        return np.where(np.isfinite(t), t, 0.0)

    n = np.cross(tangent(1), tangent(0))
    nn = np.linalg.norm(n, axis=-1)
    pn = np.linalg.norm(pts, axis=-1)
    cos = np.abs(np.einsum("ijk,ijk->ij", n, pts)) / np.where(nn * pn > 0, nn * pn, np.inf)
    angle = np.degrees(np.arccos(np.clip(cos, 0.0, 1.0)))
    p = np.clip((angle - start_deg) / (end_deg - start_deg), 0.0, 1.0)
    return np.where((nn > 0) & np.isfinite(z), p, 0.0)
