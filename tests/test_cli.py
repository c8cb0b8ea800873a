"""The ``laxray`` command, run in-process through :func:`laxray.cli.main`."""

from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from laxray import load_scene, render
from laxray.cli import main


def files(folder: Path) -> set[str]:
    """Every entry of a folder, hidden temporaries included."""
    return {p.name for p in folder.iterdir()}


@pytest.fixture(scope="module")
def scene_file(tmp_path_factory: pytest.TempPathFactory) -> Path:
    path = tmp_path_factory.mktemp("scene") / "scene.json"
    assert main(["scene", "--occluders", "4", "--seed", "3", "-o", str(path)]) == 0
    return path


@pytest.fixture
def work(tmp_path: Path, scene_file: Path) -> Path:
    """A folder holding only a copy of the scene file."""
    (tmp_path / "scene.json").write_text(scene_file.read_text())
    return tmp_path


def expect_error(capsys: pytest.CaptureFixture, argv: list[str], *fragments: str) -> str:
    """Run ``argv``, check exit status 2 and a one-line-style error naming ``fragments``."""
    code = main(argv)
    err = capsys.readouterr().err
    assert code == 2, err
    assert "laxray: error: " in err
    assert "Traceback" not in err
    for f in fragments:
        assert f in err, err
    return err


# ---------------------------------------------------------------------------------------------
# commands that work


def test_scene_writes_a_loadable_scene(tmp_path: Path, capsys: pytest.CaptureFixture) -> None:
    out = tmp_path / "s.json"
    assert main(["scene", "--occluders", "3", "--seed", "7", "-o", str(out)]) == 0
    scene = load_scene(out)
    assert len(scene.occluders) == 3
    assert scene.meta["generator"]["seed"] == 7
    assert str(out) in capsys.readouterr().out
    assert files(tmp_path) == {"s.json"}
    # same seed, same file
    again = tmp_path / "t.json"
    assert main(["scene", "--occluders", "3", "--seed", "7", "-o", str(again)]) == 0
    assert again.read_text() == out.read_text()


def test_scene_options(tmp_path: Path) -> None:
    out = tmp_path / "s.json"
    argv = ["scene", "--occluders", "5", "--seed", "1", "--jitter", "--max-visible", "0.5",
            "--target-size", "0.06", "0.05", "0.08", "-o", str(out)]
    assert main(argv) == 0
    scene = load_scene(out)
    gen = scene.meta["generator"]
    assert gen["camera_jitter"] is True and gen["max_visible"] == 0.5
    t = scene.target
    assert t.kind == "box"
    assert t.size == pytest.approx((0.06, 0.05)) and t.height == pytest.approx(0.08)


def test_render_writes_the_observation(work: Path, capsys: pytest.CaptureFixture) -> None:
    out = work / "obs.npz"
    assert main(["render", str(work / "scene.json"), "-o", str(out)]) == 0
    assert str(out) in capsys.readouterr().out
    scene = load_scene(work / "scene.json")
    obs = render(scene)
    h, w = scene.camera.height, scene.camera.width
    with np.load(out) as z:
        assert {"depth", "segmentation", "rgb", "K", "camera_to_world",
                "target_mask"} <= set(z.files)
        assert z["depth"].shape == (h, w) and z["depth"].dtype == np.float32
        assert z["segmentation"].shape == (h, w) and z["segmentation"].dtype == np.int32
        assert z["rgb"].shape == (h, w, 3) and z["rgb"].dtype == np.uint8
        assert z["target_mask"].shape == (h, w) and z["target_mask"].dtype == bool
        assert z["K"].shape == (3, 3) and z["camera_to_world"].shape == (4, 4)
        np.testing.assert_array_equal(z["depth"], obs.depth)
        np.testing.assert_array_equal(z["segmentation"], obs.segmentation)
        np.testing.assert_array_equal(z["K"], scene.camera.K)
        np.testing.assert_array_equal(z["camera_to_world"], scene.camera.camera_to_world)
        assert set(np.unique(z["segmentation"])) <= {0} | {b.id for b in scene.bodies}
    assert files(work) == {"scene.json", "obs.npz"}


def _pushable(scene_path: Path) -> tuple[int, str]:
    """An occluder and a direction that the default blade start can push some way."""
    from laxray import push

    scene = load_scene(scene_path)
    for b in scene.occluders:
        for d in ("left", "right"):
            _, r = push(scene, b.id, d, 0.05)
            if r.distance > 0.005:
                return b.id, d
    raise AssertionError("no occluder of the fixture scene can be pushed")


def test_push_moves_the_body(work: Path, capsys: pytest.CaptureFixture) -> None:
    src = work / "scene.json"
    out = work / "out.json"
    body, direction = _pushable(src)
    argv = ["push", str(src), "--body", str(body), "--direction", direction, "--distance",
            "0.05", "-o", str(out)]
    assert main(argv) == 0
    text = capsys.readouterr().out
    for word in ("distance travelled", "moved bodies", "stopped_by", "detail", str(out)):
        assert word in text
    before, after = load_scene(src), load_scene(out)
    dx = after.body(body).position[0] - before.body(body).position[0]
    assert (dx < -0.005) if direction == "left" else (dx > 0.005)
    assert after.body(body).position[1] == pytest.approx(before.body(body).position[1])
    assert after.target.position == before.target.position


def test_push_json_and_in_place(work: Path, capsys: pytest.CaptureFixture) -> None:
    src = work / "scene.json"
    body, direction = _pushable(src)
    before = load_scene(src)
    argv = ["push", str(src), "--body", str(body), "--direction", direction, "--distance",
            "0.02", "--json", "-o", str(src)]
    assert main(argv) == 0
    report = json.loads(capsys.readouterr().out)
    assert body in report["moved"]
    assert report["stopped_by"] in ("completed", "wall", "target")
    assert 0 < report["distance"] <= 0.02 + 1e-12
    after = load_scene(src)
    moved = abs(after.body(body).position[0] - before.body(body).position[0])
    assert moved == pytest.approx(report["distance"], abs=1e-9)
    assert files(work) == {"scene.json"}


def test_push_zero_distance_leaves_scene(work: Path) -> None:
    src, out = work / "scene.json", work / "out.json"
    body = load_scene(src).occluders[0].id
    argv = ["push", str(src), "--body", str(body), "--direction", "left", "--distance", "0",
            "-o", str(out)]
    assert main(argv) == 0
    assert load_scene(out).to_dict() == load_scene(src).to_dict()


def test_refused_push_is_reported(tmp_path: Path, capsys: pytest.CaptureFixture) -> None:
    """A blade that cannot get in is a result of the physics, not an error: status 0, the
    scene written unchanged."""
    from conftest import box, make_scene

    from laxray import save_scene

    src, out = tmp_path / "s.json", tmp_path / "o.json"
    save_scene(make_scene([box(1, 0.0, 0.4), box(2, -0.03, 0.2), box(3, 0.2, 0.4)], 3), src)
    argv = ["push", str(src), "--body", "1", "--direction", "right", "--distance", "0.1",
            "--json", "-o", str(out)]
    assert main(argv) == 0
    report = json.loads(capsys.readouterr().out)
    assert report["stopped_by"] == "refused" and report["distance"] == 0
    assert "body 2" in report["detail"]
    assert load_scene(out).to_dict() == load_scene(src).to_dict()


def test_push_start_option(tmp_path: Path, capsys: pytest.CaptureFixture) -> None:
    from conftest import box, make_scene

    from laxray import save_scene

    src, out = tmp_path / "s.json", tmp_path / "o.json"
    save_scene(make_scene([box(1, 0.0, 0.4), box(3, 0.2, 0.1)], 3), src)
    argv = ["push", str(src), "--body", "1", "--direction", "right", "--distance", "0.05",
            "--start", "-0.06", "0.4", "--json", "-o", str(out)]
    assert main(argv) == 0
    report = json.loads(capsys.readouterr().out)
    assert report["start"] == [-0.06, 0.4]
    # the blade travels 0.03 m before it meets the body, which then moves the remaining 0.02
    assert report["distance"] == pytest.approx(0.05)
    assert load_scene(out).body(1).position[0] == pytest.approx(0.02)


def test_demo_writes_picture_and_scene(tmp_path: Path, capsys: pytest.CaptureFixture) -> None:
    import matplotlib.image

    out = tmp_path / "nested" / "demo"
    assert main(["demo", "--occluders", "3", "--seed", "2", "--out", str(out)]) == 0
    text = capsys.readouterr().out
    assert str(out / "demo.png") in text and str(out / "scene.json") in text
    assert files(out) == {"demo.png", "scene.json"}
    assert len(load_scene(out / "scene.json").occluders) == 3
    img = matplotlib.image.imread(out / "demo.png")
    assert img.ndim == 3 and img.shape[0] > 500 and float(img.var()) > 0


@pytest.mark.parametrize("cmd", [[], ["scene"], ["render"], ["push"], ["demo"]])
def test_help(cmd: list[str], capsys: pytest.CaptureFixture) -> None:
    assert main([*cmd, "--help"]) == 0
    text = capsys.readouterr().out
    assert text.startswith("usage: laxray")
    assert "-h, --help" in text


def test_version(capsys: pytest.CaptureFixture) -> None:
    from laxray import __version__

    assert main(["--version"]) == 0
    assert __version__ in capsys.readouterr().out


def test_python_m_laxray_help() -> None:
    proc = subprocess.run([sys.executable, "-m", "laxray", "--help"], capture_output=True,
                          text=True, timeout=60)
    assert proc.returncode == 0, proc.stderr
    for cmd in ("scene", "render", "push", "demo"):
        assert cmd in proc.stdout


# ---------------------------------------------------------------------------------------------
# errors: status 2, a message, and no file left behind


@pytest.mark.parametrize("argv, fragment", [
    ([], "no command given"),
    (["fly"], "invalid choice"),
    (["scene", "--seed", "1", "-o", "x.json"], "--occluders"),
    (["scene", "--occluders", "31", "--seed", "1", "-o", "x.json"], "between 0 and 30"),
    (["scene", "--occluders", "-1", "--seed", "1", "-o", "x.json"], "between 0 and 30"),
    (["scene", "--occluders", "two", "--seed", "1", "-o", "x.json"], "integer"),
    (["scene", "--occluders", "2", "--seed", "-5", "-o", "x.json"], "non-negative"),
    (["scene", "--occluders", "2", "--seed", "1", "--max-visible", "1.5", "-o", "x.json"],
     "between 0 and 1"),
    (["scene", "--occluders", "2", "--seed", "1", "--target-size", "0.1", "0", "0.1",
      "-o", "x.json"], "positive"),
    (["scene", "--occluders", "2", "--seed", "1", "--target-size", "0.1", "0.1",
      "-o", "x.json"], "--target-size"),
    (["scene", "--occluders", "2", "--seed", "1", "--bogus", "-o", "x.json"], "--bogus"),
    (["push", "scene.json", "--body", "1", "--direction", "left", "--distance", "-0.1",
      "-o", "x.json"], "non-negative"),
    (["push", "scene.json", "--body", "1", "--direction", "left", "--distance", "nan",
      "-o", "x.json"], "finite"),
    (["push", "scene.json", "--body", "1", "--direction", "up", "--distance", "0.1",
      "-o", "x.json"], "invalid choice"),
    (["push", "scene.json", "--body", "0", "--direction", "left", "--distance", "0.1",
      "-o", "x.json"], ">= 1"),
    (["demo", "--occluders", "99"], "between 0 and 30"),
])
def test_bad_arguments(argv: list[str], fragment: str, work: Path, capsys, monkeypatch) -> None:
    monkeypatch.chdir(work)
    err = expect_error(capsys, argv, fragment)
    assert err.startswith("usage: laxray")
    assert files(work) == {"scene.json"}


def test_missing_scene_file(work: Path, capsys: pytest.CaptureFixture) -> None:
    missing = str(work / "nope.json")
    expect_error(capsys, ["render", missing, "-o", str(work / "o.npz")], "cannot read", missing)
    expect_error(capsys, ["push", missing, "--body", "1", "--direction", "left", "--distance",
                          "0.1", "-o", str(work / "o.json")], "cannot read")
    assert files(work) == {"scene.json"}


def test_invalid_scene_files(work: Path, capsys: pytest.CaptureFixture) -> None:
    (work / "junk.json").write_text("{not json")
    expect_error(capsys, ["render", str(work / "junk.json"), "-o", str(work / "o.npz")],
                 "not valid JSON")
    data = json.loads((work / "scene.json").read_text())
    a, b = data["bodies"][0], data["bodies"][1]
    b["kind"], b["center"], b["radius"] = "cylinder", list(a["center"]), 0.03
    b.pop("size", None)
    b.pop("yaw", None)
    (work / "bad.json").write_text(json.dumps(data))
    expect_error(capsys, ["render", str(work / "bad.json"), "-o", str(work / "o.npz")],
                 "overlap")
    data["bodies"] = []
    (work / "empty.json").write_text(json.dumps(data))
    expect_error(capsys, ["push", str(work / "empty.json"), "--body", "1", "--direction",
                          "left", "--distance", "0.1", "-o", str(work / "o.json")],
                 "bodies must be a non-empty list")
    assert files(work) == {"scene.json", "junk.json", "bad.json", "empty.json"}


def test_push_unknown_body_and_target(work: Path, capsys: pytest.CaptureFixture) -> None:
    src = str(work / "scene.json")
    out = str(work / "o.json")
    expect_error(capsys, ["push", src, "--body", "42", "--direction", "left", "--distance",
                          "0.1", "-o", out], "no body with id 42")
    target = load_scene(src).target_id
    expect_error(capsys, ["push", src, "--body", str(target), "--direction", "right",
                          "--distance", "0.1", "-o", out], "target")
    assert files(work) == {"scene.json"}


def test_unwritable_outputs(work: Path, capsys: pytest.CaptureFixture) -> None:
    src = str(work / "scene.json")
    (work / "afile").write_text("x")
    (work / "adir").mkdir()
    for out, fragment in [(work / "no" / "such" / "o.json", "does not exist"),
                          (work / "afile" / "o.json", "not a folder"),
                          (work / "adir", "is a folder")]:
        expect_error(capsys, ["scene", "--occluders", "2", "--seed", "0", "-o", str(out)],
                     fragment)
        expect_error(capsys, ["render", src, "-o", str(out)], fragment)
        expect_error(capsys, ["push", src, "--body", "1", "--direction", "left",
                              "--distance", "0.1", "-o", str(out)], fragment)
    expect_error(capsys, ["demo", "--occluders", "2", "--out", str(work / "afile")],
                 "not a folder")
    expect_error(capsys, ["demo", "--occluders", "2", "--out", str(work / "afile" / "d")],
                 "cannot create")
    assert files(work) == {"scene.json", "afile", "adir"}
    assert files(work / "adir") == set()


@pytest.mark.skipif(not hasattr(os, "geteuid") or os.geteuid() == 0,
                    reason="root writes into read-only folders")
def test_read_only_folder(work: Path, capsys: pytest.CaptureFixture) -> None:
    ro = work / "ro"
    ro.mkdir()
    ro.chmod(0o500)
    try:
        expect_error(capsys, ["render", str(work / "scene.json"), "-o", str(ro / "o.npz")],
                     "cannot write")
        expect_error(capsys, ["demo", "--out", str(ro)], "cannot write")
        assert files(ro) == set()
    finally:
        ro.chmod(0o700)


def test_folder_refusing_files(work: Path, capsys, monkeypatch) -> None:
    """A folder where no file can be created (as a read-only one for a non-root user) is
    reported before any work is done."""
    import tempfile

    def refuse(*args, **kwargs):
        raise PermissionError(13, "Permission denied")

    monkeypatch.setattr(tempfile, "mkstemp", refuse)
    expect_error(capsys, ["scene", "--occluders", "2", "--seed", "0", "-o",
                          str(work / "s.json")], "cannot write to folder", "Permission denied")
    expect_error(capsys, ["push", str(work / "scene.json"), "--body", "1", "--direction",
                          "left", "--distance", "0.1", "-o", str(work / "o.json")],
                 "cannot write to folder")
    expect_error(capsys, ["demo", "--out", str(work / "d")], "cannot write to folder")
    assert files(work) == {"scene.json"}


def test_impossible_generation(tmp_path: Path, capsys: pytest.CaptureFixture) -> None:
    out = tmp_path / "s.json"
    expect_error(capsys, ["scene", "--occluders", "2", "--seed", "0", "--target-size", "0.7",
                          "0.1", "0.1", "-o", str(out)], "does not fit")
    expect_error(capsys, ["scene", "--occluders", "0", "--seed", "0", "-o", str(out)],
                 "--max-visible 1")
    assert files(tmp_path) == set()
    assert main(["scene", "--occluders", "0", "--seed", "0", "--max-visible", "1", "-o",
                 str(out)]) == 0


def test_failed_write_leaves_nothing(work: Path, capsys, monkeypatch) -> None:
    """A write that fails at the last step (the rename) leaves no partial or temporary file,
    and an existing output keeps its old content."""
    src = work / "scene.json"
    old = src.read_text()

    def broken_replace(a, b):
        raise OSError(28, "No space left on device")

    monkeypatch.setattr(os, "replace", broken_replace)
    expect_error(capsys, ["render", str(src), "-o", str(work / "o.npz")], "No space left")
    expect_error(capsys, ["push", str(src), "--body", "1", "--direction", "left",
                          "--distance", "0.01", "-o", str(src)], "No space left")
    expect_error(capsys, ["demo", "--occluders", "2", "--out", str(work / "d")],
                 "No space left")
    assert files(work) == {"scene.json"}
    assert src.read_text() == old


# ---------------------------------------------------------------------------------------------
# the documentation's example scene


def test_scene_format_example_loads(tmp_path: Path, capsys: pytest.CaptureFixture) -> None:
    import re

    doc = Path(__file__).resolve().parents[1] / "docs" / "scene-format.md"
    if not doc.exists():
        pytest.skip("docs/ is not beside the tests")
    block = re.search(r"```json\n(\{\n \"format\".*?)```", doc.read_text(), re.S)
    assert block, "no example scene in docs/scene-format.md"
    path = tmp_path / "example.json"
    path.write_text(block.group(1))
    scene = load_scene(path)
    assert [b.kind for b in scene.bodies] == ["box", "cylinder", "prism", "box"]
    assert scene.target_id == 4 and scene.body(4).yaw == 0.0
    assert scene.body(2).color == (70, 110, 200)
    assert scene.meta == {"note": "hand-written example from docs/scene-format.md"}
    from laxray import Camera, visible_fraction

    default = Camera.default()
    assert scene.camera.K.tolist() == default.K.tolist()
    np.testing.assert_array_equal(scene.camera.camera_to_world, default.camera_to_world)
    assert visible_fraction(scene) == 0.0
    assert main(["render", str(path), "-o", str(tmp_path / "o.npz")]) == 0
