"""The ``laxray occupancy`` and ``laxray search`` commands, run in-process through
:func:`laxray.cli.main`."""

from __future__ import annotations

import json
import os
from pathlib import Path

import numpy as np
import pytest

from laxray import load_scene
from laxray.cli import main
from laxray.cli.common import MAX_GRID_POSES
from laxray.policy.base import DEFAULT_POLICY
from laxray.viz import OCCUPANCY_DPI, OCCUPANCY_FIGSIZE

#: Seeds of the easy two-occluder scenes DAR is expected to solve.
EASY_SEEDS = (0, 1, 2, 3, 4)


def files(folder: Path) -> set[str]:
    """Every entry of a folder, hidden temporaries included."""
    return {p.name for p in folder.iterdir()}


def expect_error(capsys: pytest.CaptureFixture, argv: list[str], *fragments: str) -> str:
    """Run ``argv``, check exit status 2 and an error message naming ``fragments``."""
    code = main(argv)
    captured = capsys.readouterr()
    err = captured.err
    assert code == 2, err
    assert "laxray: error: " in err
    assert "Traceback" not in err
    for f in fragments:
        assert f in err, err
    assert captured.out == ""
    return err


@pytest.fixture(scope="module")
def easy_scenes(tmp_path_factory: pytest.TempPathFactory) -> dict[int, Path]:
    """Two-occluder scenes with a hidden target, made by ``laxray scene``."""
    folder = tmp_path_factory.mktemp("easy")
    out = {}
    for seed in EASY_SEEDS:
        path = folder / f"easy-{seed}.json"
        assert main(["scene", "--occluders", "2", "--seed", str(seed), "-o", str(path)]) == 0
        out[seed] = path
    return out


@pytest.fixture
def work(tmp_path: Path, easy_scenes: dict[int, Path]) -> Path:
    """A folder holding only a copy of an easy scene, as scene.json."""
    (tmp_path / "scene.json").write_text(easy_scenes[0].read_text())
    return tmp_path


def _read_png(path: Path) -> np.ndarray:
    import matplotlib.image

    return matplotlib.image.imread(path)


# ---------------------------------------------------------------------------------------------
# laxray occupancy


def test_occupancy_writes_npz_and_picture(work: Path, capsys: pytest.CaptureFixture) -> None:
    out = work / "occ.npz"
    assert main(["occupancy", str(work / "scene.json"), "-o", str(out)]) == 0
    text = capsys.readouterr().out
    png = work / "occ.png"
    assert str(out) in text and str(png) in text and "entropy" in text
    assert files(work) == {"scene.json", "occ.npz", "occ.png"}

    scene = load_scene(work / "scene.json")
    h, w = scene.camera.height, scene.camera.width
    with np.load(out) as z:
        assert {"p", "P", "depth", "target_mask"} <= set(z.files)
        p, P = z["p"], z["P"]  # noqa: N806
        assert p.shape == (h, w) and np.issubdtype(p.dtype, np.floating)
        assert P.shape == (w,) and np.issubdtype(P.dtype, np.floating)
        assert p.sum() == pytest.approx(1.0) and (p >= 0).all()
        assert P.sum() == pytest.approx(1.0) and (P >= 0).all()
        np.testing.assert_allclose(P, p.sum(axis=0) / p.sum(), atol=1e-12)
        assert z["depth"].shape == (h, w) and z["target_mask"].shape == (h, w)
        assert z["target_mask"].dtype == bool
        assert list(z["grid"]) == [14, 16, 8]
        q = P[P > 0]
        c = float(-(q * np.log(q)).sum())
    assert f"{c:.4f}" in text

    img = _read_png(png)
    width, height = (round(s * OCCUPANCY_DPI) for s in OCCUPANCY_FIGSIZE)
    assert img.shape[:2] == (height, width)
    assert float(img[..., :3].var()) > 0
    assert len(np.unique(img[::5, ::5, :3].reshape(-1, 3), axis=0)) > 50


def test_occupancy_grid_and_name_without_suffix(work: Path, capsys) -> None:
    out = work / "occ"
    argv = ["occupancy", str(work / "scene.json"), "--perception", "exact", "--grid", "5", "6",
            "2", "-o", str(out)]
    assert main(argv) == 0
    assert "grid 5 x 6 x 2" in capsys.readouterr().out
    assert files(work) == {"scene.json", "occ", "occ.png"}
    with np.load(out) as z:
        assert list(z["grid"]) == [5, 6, 2]
        assert z["p"].sum() == pytest.approx(1.0) and z["P"].sum() == pytest.approx(1.0)


# ---------------------------------------------------------------------------------------------
# laxray search


def test_search_json(work: Path, capsys: pytest.CaptureFixture) -> None:
    argv = ["search", str(work / "scene.json"), "--max-steps", "4", "--json"]
    assert main(argv) == 0
    record = json.loads(capsys.readouterr().out)
    assert {"success", "steps", "actions"} <= set(record)
    assert isinstance(record["success"], bool)
    assert record["steps"] == len(record["actions"]) == len(record["records"])
    assert record["steps"] <= 4
    assert record["policy"] == DEFAULT_POLICY and record["perception"] == "exact"  # the default
    for a in record["actions"]:
        assert a["direction"] in ("left", "right") and a["distance"] > 0
    assert files(work) == {"scene.json"}  # the scene is searched, not changed


def test_search_summary(work: Path, capsys: pytest.CaptureFixture) -> None:
    assert main(["search", str(work / "scene.json")]) == 0
    text = capsys.readouterr().out
    assert f"policy {DEFAULT_POLICY}" in text and "start:" in text
    assert "success: yes" in text
    assert "step 1: body " in text
    for word in ("moved", "visible", "entropy", "decided in"):
        assert word in text


def test_dar_finds_the_target_on_easy_scenes(easy_scenes: dict[int, Path], capsys) -> None:
    found = 0
    for path in easy_scenes.values():
        assert main(["search", str(path), "--policy", "dar", "--json"]) == 0
        record = json.loads(capsys.readouterr().out)
        found += record["success"]
        if record["success"]:
            assert record["end"] == "revealed"
            assert record["records"][-1]["visible_fraction"] >= 0.9
    assert found >= len(easy_scenes) - 1


@pytest.mark.parametrize("options", [
    ["--policy", "uniform", "--fusion", "poses"],
    ["--policy", "DER-1", "--max-steps", "2", "--success", "0.5"],
])
def test_search_other_policies(options: list[str], easy_scenes, capsys) -> None:
    assert main(["search", str(easy_scenes[1]), *options, "--json"]) == 0
    record = json.loads(capsys.readouterr().out)
    assert record["policy"] == options[1].lower()
    assert record["steps"] <= (2 if "--max-steps" in options else 10)


def test_search_target_already_visible(tmp_path: Path, capsys) -> None:
    from conftest import box, make_scene

    from laxray import save_scene

    path = tmp_path / "v.json"
    save_scene(make_scene([box(1, 0.2, 0.4), box(2, -0.1, 0.2)], target_id=2), path)
    assert main(["search", str(path), "--max-steps", "0"]) == 0
    assert "success: yes, the target was already visible" in capsys.readouterr().out
    assert main(["search", str(path), "--json"]) == 0
    record = json.loads(capsys.readouterr().out)
    assert record["success"] is True and record["steps"] == 0 and record["actions"] == []


@pytest.mark.parametrize("cmd", [["occupancy"], ["search"]])
def test_help(cmd: list[str], capsys: pytest.CaptureFixture) -> None:
    assert main([*cmd, "--help"]) == 0
    text = capsys.readouterr().out
    assert text.startswith("usage: laxray")


# ---------------------------------------------------------------------------------------------
# errors: status 2, a message, and no file left behind


@pytest.mark.parametrize("argv, fragments", [
    (["search", "scene.json", "--policy", "greedy"],
     ["unknown policy 'greedy'", "dar", "uniform", "der-N"]),
    (["search", "scene.json", "--policy", "der-0"], ["der-0", "at least 1"]),
    (["search", "scene.json", "--policy", "der-x"], ["unknown policy"]),
    (["search", "scene.json", "--perception", "xray"], ["unknown perception", "exact", "learned"]),
    (["search", "scene.json", "--fusion", "mean"], ["--fusion", "invalid choice"]),
    (["search", "scene.json", "--max-steps", "-1"], ["--max-steps", "non-negative"]),
    (["search", "scene.json", "--max-steps", "2.5"], ["--max-steps", "integer"]),
    (["search", "scene.json", "--success", "0"], ["--success", "(0, 1]"]),
    (["search", "scene.json", "--success", "1.2"], ["--success", "(0, 1]"]),
    (["search", "scene.json", "--success", "inf"], ["--success", "finite"]),
    (["search"], ["SCENE.json"]),
    (["occupancy", "scene.json", "--perception", "net", "-o", "o.npz"],
     ["unknown perception 'net'"]),
    (["occupancy", "scene.json", "--grid", "0", "4", "4", "-o", "o.npz"],
     ["--grid", "positive integer"]),
    (["occupancy", "scene.json", "--grid", "4", "-2", "4", "-o", "o.npz"],
     ["--grid", "positive integer"]),
    (["occupancy", "scene.json", "--grid", "4", "four", "4", "-o", "o.npz"],
     ["--grid", "positive integer"]),
    (["occupancy", "scene.json", "--grid", "4", "4", "-o", "o.npz"], ["--grid", "3 arguments"]),
    (["occupancy", "scene.json"], ["-o/--output"]),
])
def test_bad_arguments(argv: list[str], fragments: list[str], work: Path, capsys,
                       monkeypatch) -> None:
    monkeypatch.chdir(work)
    err = expect_error(capsys, argv, *fragments)
    assert err.startswith("usage: laxray")
    assert files(work) == {"scene.json"}


@pytest.mark.parametrize("argv, fragments", [
    (["search", "scene.json", "--perception", "learned", "--fusion", "poses"],
     ["learned perception fuses with min only"]),
    (["search", "scene.json", "--weights", "w.pt"], ["--weights is for --perception learned"]),
    (["occupancy", "scene.json", "--perception", "learned", "--grid", "4", "4", "4", "-o",
      "o.npz"], ["--grid is for --perception exact"]),
    (["search", "scene.json", "--perception", "learned", "--weights", "missing.pt"],
     ["missing.pt does not exist"]),
])
def test_bad_perception_options(argv: list[str], fragments: list[str], work: Path, capsys,
                                monkeypatch) -> None:
    monkeypatch.chdir(work)
    expect_error(capsys, argv, *fragments)
    assert files(work) == {"scene.json"}


def test_grid_too_large(work: Path, capsys: pytest.CaptureFixture) -> None:
    expect_error(capsys, ["occupancy", str(work / "scene.json"), "--grid", "100", "100", "10",
                          "-o", str(work / "o.npz")], "100000", str(MAX_GRID_POSES))
    assert files(work) == {"scene.json"}


def test_missing_and_invalid_scene_files(work: Path, capsys: pytest.CaptureFixture) -> None:
    missing = str(work / "nope.json")
    expect_error(capsys, ["search", missing], "cannot read", missing)
    expect_error(capsys, ["occupancy", missing, "-o", str(work / "o.npz")], "cannot read")
    (work / "junk.json").write_text("{not json")
    expect_error(capsys, ["search", str(work / "junk.json")], "not valid JSON")
    expect_error(capsys, ["occupancy", str(work / "junk.json"), "-o", str(work / "o.npz")],
                 "not valid JSON")
    data = json.loads((work / "scene.json").read_text())
    data["bodies"] = []
    (work / "empty.json").write_text(json.dumps(data))
    expect_error(capsys, ["search", str(work / "empty.json")], "bodies")
    assert files(work) == {"scene.json", "junk.json", "empty.json"}


def test_unwritable_outputs(work: Path, capsys: pytest.CaptureFixture) -> None:
    src = str(work / "scene.json")
    (work / "afile").write_text("x")
    (work / "adir").mkdir()
    (work / "pic.png").mkdir()
    for out, fragment in [(work / "no" / "such" / "o.npz", "does not exist"),
                          (work / "afile" / "o.npz", "not a folder"),
                          (work / "adir", "is a folder"),
                          (work / "o.png", "ends in .png"),
                          (work / "pic.npz", "is a folder")]:
        expect_error(capsys, ["occupancy", src, "-o", str(out)], fragment)
    assert files(work) == {"scene.json", "afile", "adir", "pic.png"}
    assert files(work / "adir") == files(work / "pic.png") == set()


def test_folder_refusing_files(work: Path, capsys, monkeypatch) -> None:
    import tempfile

    def refuse(*args, **kwargs):
        raise PermissionError(13, "Permission denied")

    monkeypatch.setattr(tempfile, "mkstemp", refuse)
    expect_error(capsys, ["occupancy", str(work / "scene.json"), "-o", str(work / "o.npz")],
                 "cannot write to folder", "Permission denied")
    assert files(work) == {"scene.json"}


def test_failed_write_leaves_nothing(work: Path, capsys, monkeypatch) -> None:
    def broken_replace(a, b):
        raise OSError(28, "No space left on device")

    monkeypatch.setattr(os, "replace", broken_replace)
    expect_error(capsys, ["occupancy", str(work / "scene.json"), "-o", str(work / "o.npz")],
                 "No space left")
    assert files(work) == {"scene.json"}


def test_failed_picture_undoes_the_npz(work: Path, capsys, monkeypatch) -> None:
    """The npz and its picture are written together: when the picture fails, the npz is
    removed again (or its old content put back)."""
    import laxray.viz.figures

    def broken_write(path, data):
        raise OSError(28, "No space left on device")

    monkeypatch.setattr(laxray.viz.figures, "write_atomic", broken_write)
    argv = ["occupancy", str(work / "scene.json"), "-o", str(work / "o.npz")]
    expect_error(capsys, argv, "cannot write", "o.png", "No space left")
    assert files(work) == {"scene.json"}
    (work / "o.npz").write_bytes(b"old")
    expect_error(capsys, argv, "No space left")
    assert files(work) == {"scene.json", "o.npz"}
    assert (work / "o.npz").read_bytes() == b"old"
