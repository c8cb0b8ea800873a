"""``laxray show``: an episode as a GIF and PNG frames, and the frame and file helpers."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
from PIL import Image

from laxray import generate_scene, render, save_scene
from laxray.cli import main
from laxray.search import search
from laxray.viz.episode import (
    FRAME_DPI,
    FRAME_FIGSIZE,
    episode_frame,
    frame_size,
    gif_bytes,
    write_frames,
    write_gif,
)


@pytest.fixture(scope="module")
def scene_file(tmp_path_factory: pytest.TempPathFactory) -> Path:
    path = tmp_path_factory.mktemp("show") / "scene.json"
    assert main(["scene", "--occluders", "3", "--seed", "1", "-o", str(path)]) == 0
    return path


def not_blank(image: np.ndarray) -> bool:
    """Many colours and real contrast: a picture, not an empty canvas."""
    rgb = image[..., :3].astype(float)
    return rgb.std() > 20 and len(np.unique(image[::5, ::5, :3].reshape(-1, 3), axis=0)) > 100


def expect_error(capsys, argv: list[str], *fragments: str) -> None:
    code = main(argv)
    err = capsys.readouterr().err
    assert code == 2, err
    assert "laxray: error: " in err and "Traceback" not in err
    for f in fragments:
        assert f in err, err


def test_show_writes_gif_and_frames(scene_file: Path, tmp_path: Path, capsys) -> None:
    gif, folder = tmp_path / "episode.gif", tmp_path / "frames"
    (tmp_path / "frames").mkdir()
    (folder / "step-17.png").write_bytes(b"stale")  # from an older, longer episode
    (folder / "notes.txt").write_text("mine")
    assert main(["show", str(scene_file), "--policy", "dar", "-o", str(gif),
                 "--frames", str(folder)]) == 0
    out = capsys.readouterr().out
    episode = search(generate_scene(3, 1), "dar")
    n = episode.steps + 1
    assert f"wrote {gif}: {n} frames of 960 x 368 pixels" in out
    assert ("yes" if episode.success else "no") in out.splitlines()[-3]
    for k, rec in enumerate(episode.records, 1):
        assert f"step {k}: body {rec.action['label']} {rec.action['direction']}" in out
    h, w = frame_size()
    with Image.open(gif) as im:
        assert im.format == "GIF" and im.size == (w, h) and im.n_frames == n
        im.seek(n - 1)
        assert not_blank(np.asarray(im.convert("RGB")))
    pngs = sorted(p.name for p in folder.glob("*.png"))
    assert pngs == [f"step-{k:02d}.png" for k in range(n)]
    assert (folder / "notes.txt").read_text() == "mine"
    for p in folder.glob("*.png"):
        with Image.open(p) as im:
            assert im.format == "PNG" and im.size == (w, h)
            assert not_blank(np.asarray(im.convert("RGB")))
    assert not [p for p in tmp_path.rglob(".*.tmp")]  # no temporary left behind


def test_show_frames_only_creates_the_folder(scene_file: Path, tmp_path: Path, capsys) -> None:
    folder = tmp_path / "new" / "frames"
    assert main(["show", str(scene_file), "--policy", "dar", "--max-steps", "1",
                 "--frames", str(folder)]) == 0
    assert "wrote 2 frames" in capsys.readouterr().out
    assert {p.name for p in folder.iterdir()} == {"step-00.png", "step-01.png"}


@pytest.mark.parametrize("argv, fragments", [
    (["--policy", "dar"], ["nothing to write", "-o", "--frames"]),
    (["-o", "{tmp}/episode.png"], ["ending in .gif"]),
    (["-o", "{tmp}/missing/episode.gif"], ["does not exist"]),
    (["--frames", "{tmp}/file.txt"], ["exists and is not a folder"]),
    (["-o", "{tmp}/e.gif", "--policy", "nope"], ["unknown policy"]),
    (["-o", "{tmp}/e.gif", "--max-steps", "0"], ["positive integer"]),
    (["-o", "{tmp}/e.gif", "--fps", "0"], ["frames per second"]),
])
def test_show_bad_arguments(argv: list[str], fragments: list[str], scene_file: Path,
                            tmp_path: Path, capsys) -> None:
    (tmp_path / "file.txt").write_text("x")
    before = {p.name for p in tmp_path.iterdir()}
    expect_error(capsys, ["show", str(scene_file), *[a.format(tmp=tmp_path) for a in argv]],
                 *fragments)
    assert {p.name for p in tmp_path.iterdir()} == before


def test_show_bad_scene_file_leaves_no_folder(tmp_path: Path, capsys) -> None:
    bad = tmp_path / "bad.json"
    bad.write_text("{not json")
    expect_error(capsys, ["show", str(bad), "--frames", str(tmp_path / "frames")], "JSON")
    assert not (tmp_path / "frames").exists()


def test_no_command_lists_show(capsys) -> None:
    assert main([]) == 2
    assert " show," in capsys.readouterr().err


# ---------------------------------------------------------------------------------------------
# the frame and the files


def test_frame_without_a_push_or_belief() -> None:
    scene = generate_scene(2, 3)
    frame = episode_frame(scene, render(scene), title="just the scene", dpi=40)
    assert frame.shape == (round(FRAME_FIGSIZE[1] * 40), round(FRAME_FIGSIZE[0] * 40), 3)
    assert not_blank(frame)
    assert frame_size(FRAME_DPI) == (368, 960)


def test_refused_push_frame(tmp_path: Path) -> None:
    scene = generate_scene(3, 5)
    body = scene.occluders[0]
    push = {"body": None, "label": None, "direction": "right",
            "start": list(body.position), "requested": 0.1, "distance": 0.0, "moved": [],
            "stopped_by": "refused", "detail": f"body {body.id} blocks the blade's way in"}
    frame = episode_frame(scene, render(scene), push=push, before=scene, step=1, visible=0.0)
    assert frame.shape == (*frame_size(), 3) and not_blank(frame)


def test_gif_and_png_files(tmp_path: Path) -> None:
    rng = np.random.default_rng(0)
    frames = [rng.integers(0, 255, (30, 40, 3), dtype=np.uint8) for _ in range(3)]
    path = write_gif(frames, tmp_path / "a.gif", fps=2)
    with Image.open(path) as im:
        assert im.n_frames == 3 and im.size == (40, 30) and im.info["duration"] == 500
    written = write_frames(frames, tmp_path / ".")
    assert [p.name for p in written] == ["step-00.png", "step-01.png", "step-02.png"]
    with Image.open(written[1]) as im:
        assert np.array_equal(np.asarray(im), frames[1])  # PNG is lossless
    with pytest.raises(ValueError, match="no frames"):
        gif_bytes([])
    with pytest.raises(ValueError, match="different sizes"):
        gif_bytes([frames[0], frames[0][:10]])
    with pytest.raises(ValueError, match="uint8"):
        gif_bytes([frames[0].astype(float)])


def test_scene_with_visible_target_gives_one_frame(tmp_path: Path, capsys) -> None:
    scene = generate_scene(0, 2, max_visible=1.0)
    path = tmp_path / "open.json"
    save_scene(scene, path)
    assert main(["show", str(path), "-o", str(tmp_path / "e.gif")]) == 0
    out = capsys.readouterr().out
    assert "already visible" in out and "1 frame of 960 x 368" in out
