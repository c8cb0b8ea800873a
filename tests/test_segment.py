"""Depth-discontinuity segmentation and colour target detection (laxray.perception.segment)."""

from __future__ import annotations

import math

import numpy as np
import pytest
from conftest import box, cyl, make_scene
from hypothesis import given
from hypothesis import strategies as st
from hypothesis.extra.numpy import arrays

from laxray import Camera, Shelf
from laxray.perception.segment import (
    detect_target,
    match_labels,
    rgb_to_hsv,
    segment_depth,
    segmentation_iou,
)
from laxray.render import render
from laxray.scene import Body
from laxray.sim import generate_scene

#: Scenes of the paper's distribution used for the quality checks (not tuned on: any seeds do).
QUALITY_SEEDS = range(500, 532)


def _segment(obs, **kw) -> np.ndarray:
    return segment_depth(obs.depth, obs.camera, obs.shelf, **kw)


@pytest.fixture(scope="module")
def scenes() -> list:
    return [generate_scene((2, 4, 6, 8)[i % 4], seed=s, max_visible=1.0)
            for i, s in enumerate(QUALITY_SEEDS)]


def test_mean_iou_on_generated_scenes(scenes) -> None:
    means = [segmentation_iou(_segment(obs), obs.segmentation)[0]
             for obs in (render(s) for s in scenes)]
    assert np.nanmean(means) >= 0.9
    assert np.nanmin(means) >= 0.7


def test_mean_iou_with_a_jittered_camera_and_sensor_noise(scenes) -> None:
    rng = np.random.default_rng(7)
    means = []
    for s in scenes[:16]:
        obs = render(s, s.camera.jittered(rng))
        z = obs.depth.astype(np.float64)
        noisy = z + rng.normal(0.0, 0.001, z.shape) * z**2
        noisy[rng.random(z.shape) < 0.01] = np.nan  # dropped readings
        lab = segment_depth(noisy, obs.camera, obs.shelf, noise=0.001)
        means.append(segmentation_iou(lab, obs.segmentation)[0])
    assert np.nanmean(means) >= 0.9


def test_two_bodies_at_different_depths_are_two_regions() -> None:
    scene = make_scene([box(1, -0.08, 0.15), cyl(2, 0.0, 0.35), box(3, 0.15, 0.45)], 3)
    obs = render(scene)
    lab = _segment(obs)
    matched = match_labels(lab, obs.segmentation)
    assert set(matched) == {1, 2, 3}
    regions = [m[0] for m in matched.values()]
    assert len(set(regions)) == 3
    assert all(iou >= 0.9 for _, iou in matched.values())


def test_empty_shelf_has_no_region() -> None:
    shelf = Shelf()
    cam = Camera.default(shelf.width, shelf.depth, shelf.height)
    scene = make_scene([cyl(1, 0.0, 0.3)], 1)
    empty = np.asarray(render(scene).depth, dtype=np.float64).copy()
    from laxray.render import background

    empty[:] = background(cam, shelf)[0]
    assert not segment_depth(empty, cam, shelf).any()


def test_holes_take_their_surroundings_label() -> None:
    scene = make_scene([box(1, -0.05, 0.2, 0.08, 0.08), box(2, 0.12, 0.4)], 2)
    obs = render(scene)
    z = obs.depth.astype(np.float64)
    ys, xs = np.nonzero(obs.segmentation == 1)
    cy, cx = int(np.median(ys)), int(np.median(xs))
    z[cy - 2:cy + 3, cx - 2:cx + 3] = np.nan
    lab = segment_depth(z, obs.camera, obs.shelf)
    assert lab[cy, cx] != 0
    assert lab[cy, cx] == lab[cy - 6, cx]
    unfilled = segment_depth(z, obs.camera, obs.shelf, fill_holes=False)
    assert unfilled[cy, cx] == 0


def test_labels_are_numbered_from_one_without_gaps(scenes) -> None:
    obs = render(scenes[3])
    lab = _segment(obs)
    assert lab.dtype == np.int32
    values = np.unique(lab)
    assert values[0] == 0
    assert list(values[1:]) == list(range(1, len(values)))


@pytest.mark.parametrize(
    ("depth", "message"),
    [(np.zeros((10, 10)), "shape"), (np.full((256, 256), np.nan), "no valid reading"),
     (np.zeros((256, 256, 1)), "2-D"), (np.full((256, 256), "a"), "real-valued")],
)
def test_bad_depth_is_refused(depth: np.ndarray, message: str) -> None:
    shelf = Shelf()
    cam = Camera.default(shelf.width, shelf.depth, shelf.height)
    with pytest.raises(ValueError, match=message):
        segment_depth(depth, cam, shelf)


def test_bad_parameters_are_refused() -> None:
    shelf = Shelf()
    cam = Camera.default(shelf.width, shelf.depth, shelf.height)
    depth = np.ones((cam.height, cam.width))
    with pytest.raises(ValueError, match="noise"):
        segment_depth(depth, cam, shelf, noise=-1.0)
    with pytest.raises(ValueError, match="min_size"):
        segment_depth(depth, cam, shelf, min_size=0)
    with pytest.raises(TypeError, match="camera"):
        segment_depth(depth, "camera", shelf)  # type: ignore[arg-type]
    with pytest.raises(TypeError, match="shelf"):
        segment_depth(depth, cam, (0.6, 0.6, 0.6))  # type: ignore[arg-type]


labels = arrays(np.int32, (12, 14), elements=st.integers(0, 5))


@given(labels, st.permutations(range(1, 9)))
def test_iou_of_a_relabelled_truth_is_one(truth: np.ndarray, perm: list[int]) -> None:
    mapping = np.array([0, *perm], dtype=np.int32)
    mean, per_body = segmentation_iou(mapping[truth], truth, min_pixels=1)
    if per_body:
        assert mean == pytest.approx(1.0)
        assert all(v == pytest.approx(1.0) for v in per_body.values())
    else:
        assert math.isnan(mean)


@given(labels, labels)
def test_iou_is_between_zero_and_one(pred: np.ndarray, truth: np.ndarray) -> None:
    for region, iou in match_labels(pred, truth, min_pixels=1).values():
        assert 0.0 <= iou <= 1.0
        assert (region == 0) == (iou == 0.0)


def test_one_region_over_two_bodies_scores_below_one() -> None:
    truth = np.zeros((10, 10), dtype=np.int32)
    truth[:, :5], truth[:, 5:] = 1, 2
    mean, _ = segmentation_iou(np.ones_like(truth), truth, min_pixels=1)
    assert mean == pytest.approx(0.5)


def test_detect_target_matches_the_visible_mask(scenes) -> None:
    seen = 0
    for s in scenes:
        obs = render(s)
        mask = detect_target(obs.rgb)
        truth = obs.target_mask
        if truth.sum() < 20:
            assert mask.sum() <= truth.sum()
            continue
        seen += 1
        assert (mask & truth).sum() / (mask | truth).sum() >= 0.9
    assert seen >= 5


def test_detect_target_hue_range_wraps_through_red() -> None:
    img = np.zeros((20, 20, 3), dtype=np.uint8)
    img[:10] = (220, 30, 40)  # red, hue ~357
    img[10:] = (40, 190, 60)  # the simulator's green
    red = detect_target(img, hue=(340, 20), min_pixels=1)
    assert red[:10].all() and not red[10:].any()
    green = detect_target(img, min_pixels=1)
    assert green[10:].all() and not green[:10].any()


def test_detect_target_removes_speckle() -> None:
    img = np.zeros((30, 30, 3), dtype=np.uint8)
    img[2, 2] = (40, 190, 60)
    img[10:20, 10:20] = (40, 190, 60)
    mask = detect_target(img, min_pixels=10)
    assert not mask[2, 2] and mask[10:20, 10:20].all()


def test_rgb_to_hsv_of_primaries() -> None:
    h, s, v = rgb_to_hsv(np.array([[255, 0, 0], [0, 255, 0], [0, 0, 255], [128, 128, 128]],
                                  dtype=np.uint8))
    assert h[:3] == pytest.approx([0.0, 120.0, 240.0])
    assert s == pytest.approx([1.0, 1.0, 1.0, 0.0])
    assert v[3] == pytest.approx(128 / 255)


@pytest.mark.parametrize(
    ("kwargs", "message"),
    [({"hue": "green"}, "hue"), ({"min_saturation": 2.0}, "min_saturation"),
     ({"min_pixels": 0}, "min_pixels")],
)
def test_detect_target_bad_input(kwargs: dict, message: str) -> None:
    with pytest.raises(ValueError, match=message):
        detect_target(np.zeros((4, 4, 3), dtype=np.uint8), **kwargs)
    with pytest.raises(ValueError, match="rgb"):
        detect_target(np.zeros((4, 4), dtype=np.uint8))


def test_colour_splits_touching_coplanar_bodies() -> None:
    # two boxes side by side, front faces in one plane: depth alone sees one surface
    a = box(1, -0.05, 0.2, sx=0.1)
    b = Body(2, "box", 0.1, center=(0.05, 0.2), size=(0.1, 0.05), yaw=0.0,
             color=(70, 110, 200))
    obs = render(make_scene([a, b, cyl(3, 0.2, 0.45)], 3))
    depth_only = _segment(obs)
    both = _segment(obs, rgb=obs.rgb)
    assert segmentation_iou(depth_only, obs.segmentation)[0] < 0.7  # one region over two
    assert segmentation_iou(both, obs.segmentation)[0] > 0.85
    assert segmentation_iou(both, obs.segmentation)[0] > segmentation_iou(
        depth_only, obs.segmentation)[0] + 0.1


def test_colour_keeps_each_body_one_region_on_primesense_frames(scenes) -> None:
    from laxray.robot.sensor import PRIMESENSE

    rng = np.random.default_rng(11)
    plain, coloured = [], []
    for s in scenes[:16]:
        obs = render(s)
        depth, rgb = PRIMESENSE.apply(obs.depth, obs.rgb, rng, obs.camera)
        real = np.isfinite(depth)
        truth = np.where(real, obs.segmentation, 0)
        for out, kw in ((plain, {}), (coloured, {"rgb": rgb})):
            lab = segment_depth(depth, obs.camera, obs.shelf,
                                noise=PRIMESENSE.effective_sigma, **kw)
            out.append(segmentation_iou(np.where(real, lab, 0), truth)[0])
    assert np.nanmean(coloured) >= 0.95
    assert np.nanmean(coloured) >= np.nanmean(plain)


def test_colour_does_not_change_the_noiseless_segmentation_much(scenes) -> None:
    for s in scenes[:12]:
        obs = render(s)
        lab = _segment(obs, rgb=obs.rgb)
        assert segmentation_iou(lab, obs.segmentation)[0] >= segmentation_iou(
            _segment(obs), obs.segmentation)[0] - 0.02


def test_bad_colour_image_is_refused() -> None:
    obs = render(generate_scene(2, seed=1))
    with pytest.raises(ValueError, match="rgb"):
        _segment(obs, rgb=obs.rgb[:-1])
    with pytest.raises(ValueError, match="rgb"):
        _segment(obs, rgb=obs.rgb.astype(float))
