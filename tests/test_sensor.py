"""The PrimeSense-like sensor model, and search / benchmark with it."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from laxray import generate_scene, render
from laxray.bench.runner import Task, make_tasks
from laxray.bench.store import episode_key
from laxray.camera import Camera
from laxray.perception.frame import drop_specks, robot_view, target_labels
from laxray.robot.sensor import PRIMESENSE, SensorNoise, default_intrinsics
from laxray.search import search

QUIET = dict(edge_dropout=0.0, graze_start_deg=89.0, graze_end_deg=90.0, baseline=0.0,
             rgb_sigma=0.0)


def _wall(z: float = 1.0, size: int = 64) -> tuple[np.ndarray, np.ndarray]:
    return np.full((size, size), z, np.float32), np.full((size, size, 3), 120, np.uint8)


def test_defaults_and_effective_sigma() -> None:
    s = SensorNoise()
    assert s == PRIMESENSE
    # Khoshelham & Elberink: 1.6 mm at 1 m in all (noise and quantisation), 7 cm steps at 5 m
    assert s.effective_sigma == pytest.approx(0.0016, abs=5e-5)
    assert s.inverse_depth_step * 25 == pytest.approx(0.07, abs=0.003)
    assert set(s.to_dict()) >= {"depth_sigma", "inverse_depth_step", "baseline"}


def test_depth_noise_grows_with_depth_squared() -> None:
    rng = np.random.default_rng(0)
    for z in (0.5, 1.0, 2.0):
        d, c = _wall(z, 128)
        out, _ = SensorNoise(**QUIET).apply(d, c, rng)
        assert np.isfinite(out).all()
        sd = float(np.std(out - z))
        assert sd == pytest.approx(PRIMESENSE.effective_sigma * z * z, rel=0.25)


def test_quantisation_steps_inverse_depth() -> None:
    s = SensorNoise(depth_sigma=0.0, **QUIET)
    z = np.linspace(0.5, 3.0, 64 * 64, dtype=np.float32).reshape(64, 64)
    out, _ = s.apply(z, np.zeros((64, 64, 3), np.uint8), np.random.default_rng(1))
    k = (1.0 / out.astype(np.float64)) / s.inverse_depth_step
    assert np.allclose(k, np.round(k), atol=1e-3)
    assert np.abs(out - z).max() <= 0.5 * s.inverse_depth_step * 3.0**2 * 1.01


@pytest.mark.parametrize("baseline", [0.075, -0.075])
def test_projector_shadow_falls_beside_the_nearer_object(baseline: float) -> None:
    d = np.full((32, 96), 1.0, np.float32)
    d[:, 40:56] = 0.5  # a near object in front of a wall
    s = SensorNoise(depth_sigma=0.0, inverse_depth_step=0.0, edge_dropout=0.0,
                    graze_start_deg=89.0, graze_end_deg=90.0, baseline=baseline)
    miss = s.missing(d, np.random.default_rng(0))
    fx = default_intrinsics(96, 32)[0]
    width = fx * abs(baseline) * (1 / 0.5 - 1 / 1.0)  # disparity difference, pixels
    cols = np.flatnonzero(miss.all(axis=0))
    assert not miss[:, 40:56].any()  # the object itself is lit
    side = cols < 40 if baseline > 0 else cols >= 56  # +x projector: shadow on the left
    assert side.all()
    assert len(cols) == pytest.approx(width, abs=1.5)


def test_grazing_and_range() -> None:
    h = w = 64
    fx, fy, cx, cy = default_intrinsics(w, h)
    # a plane that the central ray meets at 87 degrees from its normal
    a = math.radians(87.0)
    n = np.array([0.0, math.sin(a), -math.cos(a)])
    u = (np.arange(w) - cx) / fx
    v = (np.arange(h) - cy) / fy
    nr = n[1] * v[:, None] + n[2] + 0.0 * u[None, :]
    with np.errstate(divide="ignore"):
        z = np.where(nr < 0, n[2] / nr, np.nan)
    z = np.where((z > 0.4) & (z < 3.0), z, np.nan).astype(np.float32)
    rn = np.sqrt(u[None, :] ** 2 + v[:, None] ** 2 + 1.0)
    angle = np.degrees(np.arccos(np.abs(nr) / rn))
    s = SensorNoise(edge_dropout=0.0, baseline=0.0)
    assert s.missing(np.full((h, w), 1.0, np.float32), np.random.default_rng(0)).sum() == 0
    miss = s.missing(z, np.random.default_rng(0))
    ok = np.isfinite(z)
    assert miss[ok & (angle > 86.0)].mean() > 0.8
    near = s.missing(np.full((h, w), 0.2, np.float32), np.random.default_rng(0))
    assert near.all()


@settings(max_examples=25, deadline=None)
@given(seed=st.integers(0, 2**32 - 1), holes=st.floats(0.0, 0.5))
def test_no_reading_stays_no_reading(seed: int, holes: float) -> None:
    rng = np.random.default_rng(seed)
    d = rng.uniform(0.4, 2.0, (16, 16)).astype(np.float32)
    d[rng.random(d.shape) < holes] = np.nan
    c = rng.integers(0, 256, (16, 16, 3), dtype=np.uint8)
    out, col = PRIMESENSE.apply(d, c, np.random.default_rng(seed))
    assert out.dtype == np.float32 and col.dtype == np.uint8 and col.shape == c.shape
    assert np.isnan(out[np.isnan(d)]).all()
    ok = np.isfinite(out)
    assert (out[ok] > 0).all()
    assert np.abs(out[ok] - d[ok]).max() < 0.05  # a few sigma at 2 m is a few cm at most


def test_seeded_and_validated() -> None:
    obs = render(generate_scene(4, 2))
    a = PRIMESENSE.apply_to_observation(obs, np.random.default_rng(5))
    b = PRIMESENSE.apply_to_observation(obs, np.random.default_rng(5))
    assert np.array_equal(a.depth, b.depth, equal_nan=True) and np.array_equal(a.rgb, b.rgb)
    assert np.isnan(a.depth).any() and not np.isnan(obs.depth).any()
    assert a.segmentation is obs.segmentation  # ground truth left as it was
    with pytest.raises(ValueError, match="edge_dropout"):
        SensorNoise(edge_dropout=1.5)
    with pytest.raises(ValueError, match="graze"):
        SensorNoise(graze_start_deg=80, graze_end_deg=70)
    with pytest.raises(ValueError, match="camera"):
        PRIMESENSE.apply(obs.depth[:10], obs.rgb[:10], np.random.default_rng(0), obs.camera)


def test_robot_view_segments_the_noisy_frame() -> None:
    scene = generate_scene(4, 6, max_visible=1.0)
    obs = render(scene)
    noisy = PRIMESENSE.apply_to_observation(obs, np.random.default_rng(0))
    view = robot_view(noisy, PRIMESENSE.effective_sigma)
    assert view.amodal_mask is None
    assert not np.array_equal(view.segmentation, obs.segmentation)  # not the renderer's
    if view.target_mask.any():
        labels = np.unique(view.segmentation[view.target_mask])
        assert len(labels) == 1 and labels[0] == view.segmentation.max()
    # target masks agree with the truth where the target is visible
    inter = (view.target_mask & obs.target_mask).sum()
    union = (view.target_mask | obs.target_mask).sum()
    assert union == 0 or inter / union > 0.8


def test_target_labels_and_specks() -> None:
    seg = np.array([[1, 1, 2, 2], [1, 1, 2, 2]])
    mask = np.array([[False, False, True, True], [False, False, True, False]])
    out = target_labels(seg, mask)
    assert (out[:, 2:] == 3).all() and (out[:, :2] == 1).all()
    depth = np.ones((2, 4))
    depth[:, :2] = np.nan
    assert (drop_specks(seg, depth, min_pixels=3)[:, :2] == 0).all()


def test_search_with_noise_is_seeded() -> None:
    scene = generate_scene(4, 12)
    a = search(scene, "dar", noise=PRIMESENSE, noise_seed=3)
    b = search(scene, "dar", noise=PRIMESENSE, noise_seed=3)
    assert a.actions == b.actions and a.success == b.success
    assert a.meta["noise"]["depth_sigma"] == PRIMESENSE.depth_sigma


def test_noise_is_part_of_the_episode_key() -> None:
    plain = make_tasks(["dar"], [2], 1, 0)[0]
    noisy = make_tasks(["dar"], [2], 1, 0, noise="primesense")[0]
    oracle = make_tasks(["oracle"], [2], 1, 0, noise="primesense")[0]
    assert plain.key != noisy.key and oracle.noise == ""
    # records written before the option (no "noise" field) keep their key
    old = {k: v for k, v in vars(plain).items() if k != "noise"}
    assert episode_key(old) == plain.key == ("dar|exact|min|2|0|" f"{plain.scene_seed}|10|0.9")
    with pytest.raises(ValueError, match="noise"):
        make_tasks(["dar"], [2], 1, 0, noise="kinect9")
    assert isinstance(noisy, Task)


def test_camera_default_intrinsics_match() -> None:
    cam = Camera.default()
    assert default_intrinsics(cam.width, cam.height) == pytest.approx(
        (cam.fx, cam.fy, cam.cx, cam.cy))
