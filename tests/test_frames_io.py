"""Camera-driver file formats: REP 118 depth (PNG mm / npy m), RGB PNG, camera, shelf, pose."""

from __future__ import annotations

import json
import math
from pathlib import Path

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st
from hypothesis.extra import numpy as hnp

from laxray.camera import Camera
from laxray.robot.frames_io import (
    FrameError,
    depth_png_bytes,
    read_camera,
    read_depth,
    read_pose,
    read_rgb,
    read_shelf,
    rgb_png_bytes,
    write_frame,
)
from laxray.scene import Shelf

FIXTURE = [HealthCheck.function_scoped_fixture]
depths = hnp.arrays(np.float32, hnp.array_shapes(min_dims=2, max_dims=2, max_side=12),
                    elements=st.one_of(st.just(np.nan), st.floats(0.0009765625, 64.0, width=32)))


@settings(max_examples=40, deadline=None, suppress_health_check=FIXTURE)
@given(depth=depths)
def test_depth_png_round_trip(depth: np.ndarray, tmp_path: Path) -> None:
    p = tmp_path / "d.png"
    p.write_bytes(depth_png_bytes(depth))
    back = read_depth(p)
    assert back.dtype == np.float32 and back.shape == depth.shape
    mm = np.round(depth.astype(np.float64) * 1000)
    gone = np.isnan(depth) | (mm == 0)  # 0 mm is "no reading" in the PNG encoding
    assert np.array_equal(np.isnan(back), gone)
    assert np.all(np.abs(back[~gone] - depth[~gone]) <= 0.0005 + 1e-6)


@settings(max_examples=30, deadline=None, suppress_health_check=FIXTURE)
@given(depth=depths)
def test_depth_npy_round_trip(depth: np.ndarray, tmp_path: Path) -> None:
    p = tmp_path / "d.npy"
    np.save(p, depth)
    back = read_depth(p)
    assert np.array_equal(back, depth, equal_nan=True)


def test_depth_npy_zero_and_uint16(tmp_path: Path) -> None:
    np.save(tmp_path / "z.npy", np.array([[0.0, 1.5], [-1.0, np.inf]]))
    assert np.isnan(read_depth(tmp_path / "z.npy")).sum() == 3
    np.save(tmp_path / "mm.npy", np.array([[0, 1500]], dtype=np.uint16))
    back = read_depth(tmp_path / "mm.npy")
    assert np.isnan(back[0, 0]) and back[0, 1] == pytest.approx(1.5)


def test_bad_depth_files(tmp_path: Path) -> None:
    (tmp_path / "junk.png").write_bytes(b"not a png")
    with pytest.raises(FrameError, match="cannot read"):
        read_depth(tmp_path / "junk.png")
    (tmp_path / "rgb.png").write_bytes(rgb_png_bytes(np.zeros((4, 4, 3), np.uint8)))
    with pytest.raises(FrameError, match="16-bit"):
        read_depth(tmp_path / "rgb.png")
    with pytest.raises(FrameError, match="no such file"):
        read_depth(tmp_path / "missing.png")
    with pytest.raises(FrameError, match="unknown format"):
        read_depth(tmp_path / "d.tiff")
    np.save(tmp_path / "i.npy", np.zeros((3, 3), dtype=np.int64))
    with pytest.raises(FrameError, match="float metres"):
        read_depth(tmp_path / "i.npy")


@settings(max_examples=20, deadline=None, suppress_health_check=FIXTURE)
@given(rgb=hnp.arrays(np.uint8, st.tuples(st.integers(1, 9), st.integers(1, 9), st.just(3))))
def test_rgb_round_trip(rgb: np.ndarray, tmp_path: Path) -> None:
    p = tmp_path / "c.png"
    p.write_bytes(rgb_png_bytes(rgb))
    assert np.array_equal(read_rgb(p), rgb)


def test_frame_and_json_files(tmp_path: Path) -> None:
    cam = Camera.default()
    shelf = Shelf(0.8, 0.5, 0.4)
    depth = np.full((cam.height, cam.width), 0.9, np.float32)
    rgb = np.zeros((cam.height, cam.width, 3), np.uint8)
    files = write_frame(tmp_path, depth, rgb, cam, shelf)
    assert {f.name for f in files} == {"rgb.png", "depth.png", "camera.json", "shelf.json"}
    assert read_camera(tmp_path / "camera.json") == cam
    assert read_shelf(tmp_path / "shelf.json").to_dict() == shelf.to_dict()
    # K alone (as a ROS CameraInfo gives it), and a scene file as the shelf
    d = cam.to_dict()
    for k in ("fx", "fy", "cx", "cy"):
        del d[k]
    d["K"] = np.ravel(cam.K).tolist()
    (tmp_path / "k.json").write_text(json.dumps(d))
    assert read_camera(tmp_path / "k.json") == cam
    (tmp_path / "scene.json").write_text(json.dumps({"shelf": shelf.to_dict(), "bodies": []}))
    assert read_shelf(tmp_path / "scene.json").to_dict() == shelf.to_dict()
    d["K"] = [[1, 2, 3], [0, 1, 0], [0, 0, 1]]
    (tmp_path / "skew.json").write_text(json.dumps(d))
    with pytest.raises(FrameError, match="K must be"):
        read_camera(tmp_path / "skew.json")
    (tmp_path / "bad.json").write_text("{")
    with pytest.raises(FrameError, match="not valid JSON"):
        read_camera(tmp_path / "bad.json")
    (tmp_path / "noshelf.json").write_text(json.dumps({"width": 1}))
    with pytest.raises(FrameError, match="missing depth, height"):
        read_shelf(tmp_path / "noshelf.json")


def test_pose_files(tmp_path: Path) -> None:
    m = np.eye(4)
    m[:3, 3] = [0.1, -0.2, 1.0]
    (tmp_path / "m.json").write_text(json.dumps(m.tolist()))
    assert np.allclose(read_pose(tmp_path / "m.json"), m)
    (tmp_path / "wrapped.json").write_text(json.dumps({"matrix": m.tolist()}))
    assert np.allclose(read_pose(tmp_path / "wrapped.json"), m)
    s = math.sin(math.pi / 4)
    (tmp_path / "q.json").write_text(json.dumps({"translation": [1, 2, 3],
                                                 "rotation": [0, 0, s, s]}))
    q = read_pose(tmp_path / "q.json")
    assert np.allclose(q[:3, :3] @ [1, 0, 0], [0, 1, 0]) and np.allclose(q[:3, 3], [1, 2, 3])
    bad = m.copy()
    bad[0, 0] = 2.0
    (tmp_path / "bad.json").write_text(json.dumps(bad.tolist()))
    with pytest.raises(FrameError, match="rigid"):
        read_pose(tmp_path / "bad.json")
