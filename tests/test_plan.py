"""`laxray plan`: driver files in, a push and its waypoints out, history kept between calls."""

from __future__ import annotations

import json
import math
import shutil
from pathlib import Path

import numpy as np
import pytest

from laxray import generate_scene, render
from laxray.cli import main
from laxray.render import visible_fraction
from laxray.robot.frames_io import depth_png_bytes, read_camera, read_depth, read_rgb, read_shelf
from laxray.robot.plan import PlanState, plan_step
from laxray.robot.sensor import PRIMESENSE
from laxray.scene import save_scene
from laxray.sim.physics import push

WAYPOINTS = ["pre-insertion", "insertion", "push", "retract", "back-out", "home"]


@pytest.fixture(scope="module")
def frame(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """A hidden-target scene rendered with noise as a camera driver would write it."""
    d = tmp_path_factory.mktemp("frame")
    save_scene(generate_scene(4, 3), d / "scene.json")
    assert main(["render", str(d / "scene.json"), "--noise", "--format", "png",
                 "--out-dir", str(d)]) == 0
    return d


def _plan(d: Path, *extra: str, state: Path | None = None) -> list[str]:
    return ["plan", "--rgb", str(d / "rgb.png"), "--depth", str(d / "depth.png"),
            "--camera", str(d / "camera.json"), "--shelf", str(d / "shelf.json"),
            "--state", str(state or d / "state.npz"), *extra]


def _run(argv: list[str], capsys: pytest.CaptureFixture) -> dict:
    assert main(argv) == 0
    return json.loads(capsys.readouterr().out)


def test_render_png_writes_the_driver_formats(frame: Path) -> None:
    depth = read_depth(frame / "depth.png")
    cam = read_camera(frame / "camera.json")
    assert depth.shape == (cam.height, cam.width) and np.isnan(depth).any()  # noisy, holes
    assert read_rgb(frame / "rgb.png").shape == (cam.height, cam.width, 3)
    assert read_shelf(frame / "shelf.json").width > 0


def test_plan_gives_a_push_and_keeps_the_history(frame: Path, tmp_path: Path,
                                                 capsys: pytest.CaptureFixture) -> None:
    state = tmp_path / "state.npz"
    out = _run(_plan(frame, "--reset", state=state), capsys)
    assert out["status"] == "push" and out["step"] == 1
    assert out["direction"] in ("left", "right") and out["distance"] > 0
    shelf = read_shelf(frame / "shelf.json")
    x, y, z = out["start"]["shelf"]
    assert abs(x) < shelf.width / 2 and 0 < y < shelf.depth and 0 < z < shelf.height
    cam = read_camera(frame / "camera.json")
    w2c = np.asarray(cam.world_to_camera)
    assert np.allclose(out["start"]["camera"], w2c[:3, :3] @ [x, y, z] + w2c[:3, 3])
    assert [w["name"] for w in out["waypoints"]] == WAYPOINTS
    assert out["waypoints_frame"] == "shelf"
    pre, start, end = (np.array(w["position"]) for w in out["waypoints"][:3])
    assert pre[1] < 0 < start[1]  # outside the shelf, then in
    assert math.isclose(abs(end[0] - start[0]), out["distance"])
    first = PlanState.load(state)
    again = _run(_plan(frame, state=state), capsys)
    assert again["step"] == 2  # the state was read and used
    second = PlanState.load(state)
    assert np.all(second.belief.fused <= first.belief.fused + 1e-12)
    assert _run(_plan(frame, "--reset", state=state), capsys)["step"] == 1


def test_waypoints_in_the_robot_base_frame(frame: Path, tmp_path: Path,
                                           capsys: pytest.CaptureFixture) -> None:
    s = math.sin(math.pi / 8)
    t = {"translation": [0.5, 0.1, 1.1], "rotation": [0.0, s, 0.0, math.cos(math.pi / 8)]}
    (tmp_path / "T.json").write_text(json.dumps(t))
    out = _run(_plan(frame, "--base-from-camera", str(tmp_path / "T.json"),
                     state=tmp_path / "s.npz"), capsys)
    assert out["waypoints_frame"] == "base"
    from laxray.robot.frames_io import read_pose

    m = read_pose(tmp_path / "T.json")
    cam_start = np.array(out["start"]["camera"])
    assert np.allclose(out["start"]["base"], m[:3, :3] @ cam_start + m[:3, 3])
    assert np.allclose(out["waypoints"][1]["position"], out["start"]["base"])
    assert np.allclose(np.linalg.norm(out["push_axis"]["base"]), 1.0)


def test_the_robot_loop_in_simulation() -> None:
    """render (noisy) -> plan_step -> push in FOSS -> ... : the whole loop through the function."""
    scene = generate_scene(4, 21)
    rng = np.random.default_rng(0)
    state = None
    for step in range(1, 5):
        obs = PRIMESENSE.apply_to_observation(render(scene), rng)
        result, state = plan_step(obs.depth, obs.rgb, obs.camera, obs.shelf, obs.target_size,
                                  policy="dar", state=state)
        assert result["step"] == step
        if result["status"] != "push":
            break
        scene, _ = push(scene, None, result["direction"], result["distance"],
                        start=tuple(result["start"]["shelf"][:2]))
    assert state is not None and state.belief.step == step
    assert visible_fraction(scene) > 0.0 or result["status"] == "push"


def test_a_visible_target_is_found() -> None:
    for seed in range(40):
        scene = generate_scene(2, seed, max_visible=1.0)
        if visible_fraction(scene) > 0.99:
            break
    obs = render(scene)
    result, _ = plan_step(obs.depth, obs.rgb, obs.camera, obs.shelf, obs.target_size,
                          target_visible=True)
    assert result["status"] == "found" and result["target"]["visible_estimate"] >= 0.9
    assert "waypoints" not in result


def _corrupt(d: Path, what: str) -> None:
    if what == "size":
        cam = json.loads((d / "camera.json").read_text())
        cam["width"] = 128
        (d / "camera.json").write_text(json.dumps(cam))
    elif what == "empty":
        shape = read_depth(d / "depth.png").shape
        (d / "depth.png").write_bytes(depth_png_bytes(np.full(shape, np.nan)))
    elif what == "colour":
        rgb = read_rgb(d / "rgb.png")
        from laxray.robot.frames_io import rgb_png_bytes

        (d / "rgb.png").write_bytes(rgb_png_bytes(np.full_like(rgb, 128)))
    elif what == "unreadable":
        (d / "rgb.png").write_bytes(b"\x89PNG garbage")
    elif what == "moved":
        cam = json.loads((d / "camera.json").read_text())
        cam["camera_to_world"][0][3] += 0.05
        (d / "camera.json").write_text(json.dumps(cam))


@pytest.mark.parametrize("what, fragment", [
    ("size", "intrinsics are for 128 x 256"),
    ("empty", "no valid reading"),
    ("colour", "said to be visible but no pixel has its colour"),
    ("unreadable", "cannot read it as an image"),
    ("moved", "another camera pose"),
])
def test_bad_frames_exit_2(what: str, fragment: str, frame: Path, tmp_path: Path,
                           capsys: pytest.CaptureFixture) -> None:
    d = tmp_path / "f"
    shutil.copytree(frame, d)
    (d / "state.npz").unlink(missing_ok=True)
    if what == "moved":
        assert main(_plan(d)) == 0
        capsys.readouterr()
    _corrupt(d, what)
    extra = ["--target-visible"] if what == "colour" else []
    assert main(_plan(d, *extra)) == 2
    err = capsys.readouterr().err
    assert err.startswith("laxray: error:") and fragment in err and "Traceback" not in err
    if what == "moved":
        assert "--reset" in err


def test_render_png_needs_a_folder(frame: Path, capsys: pytest.CaptureFixture) -> None:
    assert main(["render", str(frame / "scene.json"), "--format", "png"]) == 2
    assert "--out-dir" in capsys.readouterr().err
    assert main(["render", str(frame / "scene.json")]) == 2
    assert "-o OBS.npz" in capsys.readouterr().err


def test_render_png_leaves_no_folder_on_failure(tmp_path: Path,
                                                 capsys: pytest.CaptureFixture) -> None:
    bad = tmp_path / "bad.json"
    bad.write_text("{not json")
    out = tmp_path / "new" / "frames"
    assert main(["render", str(bad), "--format", "png", "--out-dir", str(out)]) == 2
    assert "bad.json" in capsys.readouterr().err
    assert not (tmp_path / "new").exists()
    assert main(["render", str(tmp_path / "missing.json"), "--format", "png",
                 "--out-dir", str(out)]) == 2
    assert sorted(p.name for p in tmp_path.iterdir()) == ["bad.json"]


def test_search_cli_with_noise(frame: Path, capsys: pytest.CaptureFixture) -> None:
    assert main(["search", str(frame / "scene.json"), "--policy", "dar", "--noise",
                 "--max-steps", "3", "--json"]) == 0
    ep = json.loads(capsys.readouterr().out)
    assert ep["meta"]["noise"]["baseline"] == PRIMESENSE.baseline


@pytest.mark.parametrize("content", [
    b"\x93NUMPY garbage that is no archive",  # random bytes
    b"PK\x03\x04 a zip header and nothing else",  # a damaged archive
    "pickled",  # an archive with Python objects in it
    "foreign",  # an archive without the state's arrays
])
def test_a_bad_state_file_is_named(content, frame: Path, tmp_path: Path,
                                   capsys: pytest.CaptureFixture) -> None:
    state = tmp_path / "state.npz"
    if content == "pickled":
        np.savez(state, meta=np.array([{"a": 1}], dtype=object))
    elif content == "foreign":
        np.savez(state, x=np.zeros(3))
    else:
        state.write_bytes(content)
    before = state.read_bytes()
    assert main(_plan(frame, state=state)) == 2
    err = capsys.readouterr().err
    assert err.startswith(f"laxray: error: state {state}: not a laxray plan state")
    assert "--reset" in err and "allow_pickle" not in err and "Traceback" not in err
    assert state.read_bytes() == before  # left as it was


def _same_push(result: dict, action) -> bool:
    return (result["status"] == "push" and result["direction"] == action.direction
            and math.isclose(result["distance"], action.distance, abs_tol=1e-12)
            and np.allclose(result["start"]["shelf"][:2], action.start, atol=1e-12))


@pytest.mark.parametrize("policy", ["reveal", "endgame", "endgame-stops", "posterior", "uniform"])
def test_the_state_file_carries_the_policys_memory(policy: str, tmp_path: Path) -> None:
    """A search planned one call at a time, the state through a file between calls, pushes as
    the same policy kept in one process does from the same frames."""
    from laxray.perception.factory import make_perception
    from laxray.perception.frame import frame_observation
    from laxray.policy.base import make_policy

    scene = generate_scene(8, 27)  # one that takes several pushes
    perc = make_perception("exact", allow_missing=True)
    kept = make_policy(policy)
    kept.reset(perc)
    belief = None
    path = tmp_path / "state.npz"
    pushes = 0
    for step in range(1, 7):
        obs = render(scene)
        state = PlanState.load(path) if path.exists() else None
        result, new = plan_step(obs.depth, obs.rgb, obs.camera, obs.shelf, obs.target_size,
                                policy=policy, state=state)
        new.save(path)
        seen = frame_observation(obs.depth, obs.rgb, obs.camera, obs.shelf, obs.target_size,
                                 noise=PRIMESENSE.effective_sigma)
        belief = perc.update(seen, belief)
        if result["status"] != "push":
            break
        action = kept.decide(seen, belief)
        assert _same_push(result, action), step
        pushes += 1
        if policy != "uniform":  # what makes the state more than the history p'
            assert "alive" in new.policy_arrays
            assert len(new.policy_meta.get("loops", [])) == step
        scene, _ = push(scene, None, action.direction, action.distance, start=action.start)
    assert pushes >= 2


def test_a_state_of_another_policy_is_refused(frame: Path, tmp_path: Path,
                                              capsys: pytest.CaptureFixture) -> None:
    state = tmp_path / "state.npz"
    _run(_plan(frame, "--policy", "dar", state=state), capsys)
    before = state.read_bytes()
    assert main(_plan(frame, "--policy", "reveal", state=state)) == 2
    err = capsys.readouterr().err
    assert "built with the dar policy, not reveal" in err and "--reset" in err
    assert state.read_bytes() == before


def test_a_version_1_state_is_read(frame: Path, tmp_path: Path,
                                   capsys: pytest.CaptureFixture) -> None:
    """States written before the policy's memory was kept whole (version 1) still load."""
    state = tmp_path / "state.npz"
    _run(_plan(frame, "--policy", "der-2", state=state), capsys)
    with np.load(state) as z:
        arrays = {k: z[k] for k in z.files if not k.startswith("policy_")}
    meta = json.loads(str(arrays["meta"]))
    pm = meta.pop("policy_state")
    meta.pop("policy_arrays")
    meta.update(version=1, last=pm["last"], blocked=pm["blocked"])
    arrays["meta"] = np.array(json.dumps(meta))
    np.savez(state, **arrays)
    loaded = PlanState.load(state)
    assert loaded.policy == "der-2" and loaded.policy_meta["last"] == pm["last"]
    assert _run(_plan(frame, "--policy", "der-2", state=state), capsys)["step"] == 2
