"""Training data for learned occupancy: ``laxray dataset`` and its shards."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest

from laxray.cli import main
from laxray.learn.dataset import ASPECTS, DatasetSpec, load_shard, make_dataset, scene_samples
from laxray.sim import target_size_from_aspect

SMALL = DatasetSpec(scenes=3, views=2, shard_size=2, seed=5)


@pytest.fixture(scope="module")
def small(tmp_path_factory: pytest.TempPathFactory) -> Path:
    out = tmp_path_factory.mktemp("data")
    make_dataset(out, SMALL)
    return out


def test_manifest_and_shards(small: Path) -> None:
    m = json.loads((small / "manifest.json").read_text())
    assert m["format"] == "laxray-occupancy-dataset" and m["complete"]
    assert m["images"] == 6 and [s["file"] for s in m["shards"]] == ["train-00000.npz",
                                                                       "train-00001.npz"]
    z = load_shard(small / "train-00000.npz")
    assert z["depth_mm"].shape == (4, 256, 256) and z["depth_mm"].dtype == np.uint16
    assert z["occupancy"].dtype == np.uint16 and z["target_mask"].dtype == bool
    assert list(z["scene_index"]) == [0, 0, 1, 1] and list(z["view"]) == [0, 1, 0, 1]
    assert m["hidden_images"] == sum(s["hidden_images"] for s in m["shards"])


def test_labels_cover_the_true_target(small: Path) -> None:
    z = load_shard(small / "train-00000.npz")
    for i in range(len(z["view"])):
        occ = z["occupancy"][i]
        assert occ.sum() > 0
        if z["target_mask"][i].any():  # a visible target lies where the label says
            assert (occ[z["target_mask"][i]] > 0).mean() > 0.9


def test_labels_are_the_plain_pose_counts_unless_bare_shelf_is_asked() -> None:
    from laxray import Camera, Shelf
    from laxray.perception.occupancy import bare_shelf_pixels

    plain = scene_samples(DatasetSpec(scenes=1, views=2, seed=5), 0)
    zeroed = scene_samples(DatasetSpec(scenes=1, views=2, seed=5, bare_shelf=True), 0)
    for a, b in zip(plain, zeroed, strict=True):
        np.testing.assert_array_equal(a["depth_mm"], b["depth_mm"])
        K = a["K"].astype(float)  # noqa: N806
        cam = Camera(256, 256, K[0, 0], K[1, 1], K[0, 2], K[1, 2],
                     a["camera_to_world"].astype(float))
        # the labels differ only where the stored image shows the bare shelf (its depth is in
        # whole millimetres: half a millimetre more tolerance), and are zero there
        bare = bare_shelf_pixels(a["depth_mm"] / 1000.0, cam, Shelf(), 0.0055, a["target_mask"])
        differ = a["occupancy"] != b["occupancy"]
        assert differ.any() and not (differ & ~bare).any()
        assert not b["occupancy"][differ].any()


def test_manifests_from_before_the_bare_shelf_option_are_accepted(tmp_path: Path) -> None:
    spec = DatasetSpec(scenes=1, views=1, seed=5)
    make_dataset(tmp_path, spec)
    path = tmp_path / "manifest.json"
    m = json.loads(path.read_text())
    del m["spec"]["bare_shelf"]
    path.write_text(json.dumps(m))
    assert make_dataset(tmp_path, spec)["complete"]
    with pytest.raises(ValueError, match="other settings"):
        make_dataset(tmp_path, DatasetSpec(scenes=1, views=1, seed=5, bare_shelf=True))


def test_bare_shelf_labels_from_the_command_line(tmp_path: Path) -> None:
    out = tmp_path / "zeroed"
    argv = ["dataset", "--scenes", "1", "--views", "1", "--seed", "5", "--bare-shelf",
            "--out", str(out), "--no-progress"]
    assert main(argv) == 0
    assert json.loads((out / "manifest.json").read_text())["spec"]["bare_shelf"] is True
    ours = load_shard(out / "train-00000.npz")["occupancy"][0]
    spec = DatasetSpec(scenes=1, views=1, seed=5, bare_shelf=True)
    np.testing.assert_array_equal(ours, scene_samples(spec, 0)[0]["occupancy"])


def test_targets_cycle_through_the_five_aspects() -> None:
    spec = DatasetSpec(scenes=5, views=1)
    sizes = [tuple(scene_samples(spec, i)[0]["target_size"]) for i in range(5)]
    for size, aspect in zip(sizes, ASPECTS, strict=True):
        assert size == pytest.approx(target_size_from_aspect(aspect), rel=1e-5)


def test_same_seed_same_data_with_two_workers(small: Path, tmp_path: Path) -> None:
    make_dataset(tmp_path, SMALL, workers=2)
    for name in ("train-00000.npz", "train-00001.npz"):
        a, b = load_shard(small / name), load_shard(tmp_path / name)
        for key in a:
            np.testing.assert_array_equal(a[key], b[key])


def test_the_test_split_has_held_out_occluders() -> None:
    spec = DatasetSpec(split="test", scenes=6, views=1)
    base = DatasetSpec(split="train", scenes=6, views=1)
    assert not np.array_equal(scene_samples(spec, 0)[0]["depth_mm"],
                              scene_samples(base, 0)[0]["depth_mm"])


def test_resume_writes_only_missing_shards(small: Path, tmp_path: Path) -> None:
    make_dataset(tmp_path, SMALL)
    first = (tmp_path / "train-00000.npz").stat().st_mtime_ns
    (tmp_path / "train-00001.npz").unlink()
    seen = []
    make_dataset(tmp_path, SMALL, progress=seen.append)
    assert (tmp_path / "train-00000.npz").stat().st_mtime_ns == first
    assert seen == [2, 1]  # two scenes already there, one made again
    a, b = load_shard(small / "train-00001.npz"), load_shard(tmp_path / "train-00001.npz")
    np.testing.assert_array_equal(a["occupancy"], b["occupancy"])


def test_cli(tmp_path: Path, capsys: pytest.CaptureFixture) -> None:
    out = tmp_path / "d"
    argv = ["dataset", "--scenes", "1", "--views", "1", "--out", str(out), "--no-progress"]
    assert main(argv) == 0
    assert "1 images" in capsys.readouterr().out
    # other settings in the same folder: refused, nothing changed
    before = (out / "manifest.json").read_text()
    assert main(["dataset", "--scenes", "2", "--views", "1", "--out", str(out)]) == 2
    err = capsys.readouterr().err
    assert "other settings" in err and "Traceback" not in err
    assert (out / "manifest.json").read_text() == before
    for bad in (["--scenes", "0"], ["--split", "dev"], ["--views", "-1"]):
        assert main(["dataset", *bad, "--out", str(tmp_path / "never")]) == 2
        assert "Traceback" not in capsys.readouterr().err
    assert not (tmp_path / "never").exists()


def test_spec_refuses_bad_values() -> None:
    with pytest.raises(ValueError, match="split"):
        DatasetSpec(split="dev")
    with pytest.raises(ValueError, match="scenes"):
        DatasetSpec(scenes=0)


def test_ray_gives_the_same_shards(small: Path, tmp_path: Path) -> None:
    ray = pytest.importorskip("ray")
    try:
        make_dataset(tmp_path, SMALL, backend="ray")
    finally:
        ray.shutdown()
    for name in ("train-00000.npz", "train-00001.npz"):
        a, b = load_shard(small / name), load_shard(tmp_path / name)
        for key in a:
            np.testing.assert_array_equal(a[key], b[key])
