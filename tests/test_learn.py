"""The occupancy network: weights files, training, metrics, and learned perception."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

torch = pytest.importorskip("torch")

from laxray.cli import main  # noqa: E402
from laxray.learn.dataset import DatasetSpec, make_dataset  # noqa: E402
from laxray.learn.model import (  # noqa: E402
    InputNorm,
    ModelConfig,
    WeightsError,
    build,
    encode,
    load,
    save,
)
from laxray.learn.train import DataError, TrainConfig, load_split, metrics, train  # noqa: E402
from laxray.perception.learned import LearnedOccupancy, LearnedPerception  # noqa: E402
from laxray.render import render  # noqa: E402
from laxray.search import search  # noqa: E402
from laxray.sim import generate_scene  # noqa: E402

TINY = ModelConfig((4, 4, 8))


@pytest.fixture(scope="module")
def data(tmp_path_factory: pytest.TempPathFactory) -> Path:
    root = tmp_path_factory.mktemp("data")
    make_dataset(root / "train", DatasetSpec("train", scenes=2, views=2, shard_size=1, seed=3))
    make_dataset(root / "val", DatasetSpec("val", scenes=1, views=2, seed=3))
    return root


@pytest.fixture(scope="module")
def weights(tmp_path_factory: pytest.TempPathFactory) -> Path:
    torch.manual_seed(0)
    path = tmp_path_factory.mktemp("w") / "tiny.pt"
    save(path, build(TINY), InputNorm(0.7, 0.2), {"note": "untrained"})
    return path


def test_encode_channels() -> None:
    depth = np.full((2, 6, 5), 0.7, dtype=np.float32)
    depth[0, 0, 0] = np.nan
    mask = np.zeros((2, 6, 5), bool)
    mask[1, 2, 3] = True
    x = encode(depth, mask, np.array([0.05, 0.1, 0.1]), InputNorm(0.7, 0.2))
    assert x.shape == (2, 8, 6, 5) and x.dtype == np.float32
    assert x[0, 1, 0, 0] == 0 and x[0, 0, 0, 0] == 0 and x[0, 1, 1, 1] == 1
    assert x[1, 2, 2, 3] == 1 and x[1, 2].sum() == 1
    np.testing.assert_allclose(x[:, 3:6, 4, 4], [[0.5, 1, 1]] * 2)
    assert x[0, 6, 0, 0] == -1 and x[0, 6, 0, -1] == 1 and x[0, 7, -1, 0] == 1


@pytest.mark.parametrize("shape", [(256, 256), (90, 121)])
def test_network_keeps_the_image_size(shape: tuple[int, int]) -> None:
    model = build(TINY).eval()
    x = torch.from_numpy(encode(np.full((3, *shape), 0.8, np.float32),
                                np.zeros((3, *shape), bool), np.array([0.07, 0.07, 0.07])))
    with torch.inference_mode():
        assert tuple(model(x).shape) == (3, *shape)


def test_weights_round_trip_and_weights_only(weights: Path) -> None:
    model, norm, meta = load(weights)
    assert norm == InputNorm(0.7, 0.2) and meta == {"note": "untrained"}
    blob = torch.load(weights, weights_only=True)  # no code runs when the file is read
    assert blob["format"] == "laxray-occupancy-net"
    again, _, _ = load(weights)
    x = torch.from_numpy(encode(np.full((1, 64, 64), 0.8, np.float32),
                                np.zeros((1, 64, 64), bool), np.array([0.05, 0.1, 0.1])))
    with torch.inference_mode():
        torch.testing.assert_close(model(x), again(x))


def test_bad_weights_files_are_named(tmp_path: Path, weights: Path) -> None:
    with pytest.raises(WeightsError, match="does not exist"):
        load(tmp_path / "none.pt")
    junk = tmp_path / "junk.pt"
    junk.write_bytes(b"not a torch file at all")
    with pytest.raises(WeightsError, match="not a readable weights file"):
        load(junk)
    foreign = tmp_path / "foreign.pt"
    torch.save({"hello": torch.zeros(3)}, foreign)
    with pytest.raises(WeightsError, match="not a laxray occupancy network"):
        load(foreign)
    blob = torch.load(weights, weights_only=True)
    blob["config"]["widths"] = [8, 8, 8]
    mismatched = tmp_path / "mismatched.pt"
    torch.save(blob, mismatched)
    with pytest.raises(WeightsError, match="does not fit"):
        load(mismatched)
    truncated = tmp_path / "truncated.pt"
    truncated.write_bytes(weights.read_bytes()[:1000])
    with pytest.raises(WeightsError):
        load(truncated)


def test_metrics() -> None:
    y = np.zeros((3, 8, 8))
    y[:, 2:5, 2:5] = 1.0
    pred = np.stack([y[0] * 7, np.roll(y[1], 4, axis=1), y[2]])
    pred[2, 2:5, 5] = 1.0  # 9 right, 3 extra
    m = metrics(pred, y)
    np.testing.assert_allclose(m["iou"], [1.0, 0.0, 9 / 12])
    np.testing.assert_allclose(m["accuracy"], [1.0, 1 - 18 / 64, 1 - 3 / 64])
    np.testing.assert_allclose(m["soft_iou"], [1.0, 0.0, 9 / 12])


def test_train_writes_weights_checkpoint_and_resumes(data: Path, tmp_path: Path) -> None:
    out = tmp_path / "m.pt"
    cfg = TrainConfig(epochs=1, batch_size=2, widths=TINY.widths)
    lines: list[str] = []
    meta = train(data / "train", data / "val", out, cfg, progress=False, log=lines.append)
    assert out.exists() and (tmp_path / "m.pt.ckpt").exists()
    assert meta["epochs_done"] == 1 and len(meta["history"]) == 1 and "epoch 1/1" in lines[0]
    assert meta["data"]["train"]["images"] == 4 and 0 <= meta["val"]["iou"] <= 1
    with pytest.raises(DataError, match="--resume"):
        train(data / "train", data / "val", out, cfg, progress=False, log=lines.append)
    with pytest.raises(DataError, match="other settings"):
        train(data / "train", data / "val", out, TrainConfig(epochs=2, batch_size=3,
                                                              widths=TINY.widths),
              resume=True, progress=False, log=lines.append)
    # one epoch more, from the checkpoint: the first epoch's record is kept
    cfg2 = TrainConfig(epochs=1, batch_size=2, widths=TINY.widths)
    meta2 = train(data / "train", data / "val", out, cfg2, resume=True, progress=False,
                  log=lines.append)
    assert meta2["history"] == meta["history"]  # nothing left to do after epoch 1 of 1
    (tmp_path / "m.pt.ckpt").write_bytes(b"damaged")
    with pytest.raises(DataError, match="not a readable checkpoint"):
        train(data / "train", data / "val", out, cfg2, resume=True, progress=False,
              log=lines.append)


def test_train_measures_the_test_split_and_reads_it_first(data: Path, tmp_path: Path) -> None:
    cfg = TrainConfig(epochs=1, batch_size=2, widths=TINY.widths)
    with pytest.raises(DataError, match="no manifest.json"):  # before any training
        train(data / "train", data / "val", tmp_path / "x.pt", cfg, progress=False,
              log=lambda s: None, test_dir=tmp_path / "missing")
    assert not (tmp_path / "x.pt.ckpt").exists()
    meta = train(data / "train", data / "val", tmp_path / "t.pt", cfg, progress=False,
                 log=lambda s: None, test_dir=data / "val")
    assert meta["test"]["images"] == 2 and load(tmp_path / "t.pt")[2]["test"] == meta["test"]


def test_resumed_training_equals_uninterrupted(data: Path, tmp_path: Path) -> None:
    cfg = TrainConfig(epochs=2, batch_size=2, widths=TINY.widths)
    full = train(data / "train", data / "val", tmp_path / "a.pt", cfg, progress=False,
                 log=lambda s: None)

    def stop_after_first_epoch(line: str) -> None:
        if line.startswith("epoch 1/"):
            raise KeyboardInterrupt

    with pytest.raises(KeyboardInterrupt):
        train(data / "train", data / "val", tmp_path / "b.pt", cfg, progress=False,
              log=stop_after_first_epoch)
    assert torch.load(tmp_path / "b.pt.ckpt", weights_only=True)["epoch"] == 1
    resumed = train(data / "train", data / "val", tmp_path / "b.pt", cfg, resume=True,
                    progress=False, log=lambda s: None)
    assert [h["train_loss"] for h in resumed["history"]] == pytest.approx(
        [h["train_loss"] for h in full["history"]], rel=1e-6)
    assert resumed["epochs_done"] == 2


def test_load_split_refuses_bad_folders(tmp_path: Path, data: Path) -> None:
    with pytest.raises(DataError, match="no manifest.json"):
        load_split(tmp_path)
    bad = tmp_path / "bad"
    bad.mkdir()
    (bad / "manifest.json").write_text("{nope")
    with pytest.raises(DataError, match="not a readable manifest"):
        load_split(bad)
    copy = tmp_path / "copy"
    copy.mkdir()
    for f in (data / "val").iterdir():
        (copy / f.name).write_bytes(f.read_bytes())
    shard = next(copy.glob("*.npz"))
    shard.write_bytes(shard.read_bytes()[:-10])
    with pytest.raises(DataError, match="checksum"):
        load_split(copy)


def test_learned_perception_batches_like_single_calls(weights: Path) -> None:
    obs = render(generate_scene(4, 1)).without_truth()
    perc = LearnedPerception(weights)
    b1 = perc.update(obs)
    assert b1.p.shape == obs.depth.shape and b1.p.sum() == pytest.approx(1.0)
    assert b1.alive is None and 0 < b1.P.sum() <= 1 + 1e-9
    many = perc.update_many([obs, obs], b1)
    one = perc.update(obs, b1, depth=obs.depth, target_mask=obs.target_mask)
    for b in many:
        np.testing.assert_allclose(b.fused, one.fused, atol=1e-6)
    p = LearnedOccupancy(weights)(obs)
    np.testing.assert_allclose(p, b1.p, atol=1e-6)


@pytest.mark.parametrize("policy", ["dar", "der-1"])
def test_search_with_learned_perception(weights: Path, policy: str) -> None:
    ep = search(generate_scene(3, 2), policy, "learned", max_steps=2, weights=str(weights))
    assert ep.perception == "learned" and ep.steps <= 2


def test_learned_perception_refuses_pose_fusion(weights: Path) -> None:
    with pytest.raises(ValueError, match="min only"):
        search(generate_scene(3, 2), "dar", "learned", fusion="poses", weights=str(weights))


def test_cli_occupancy_learned(tmp_path: Path, weights: Path, capsys) -> None:
    scene = tmp_path / "s.json"
    assert main(["scene", "--occluders", "4", "--seed", "1", "-o", str(scene)]) == 0
    out = tmp_path / "occ.npz"
    assert main(["occupancy", str(scene), "--perception", "learned", "--weights",
                 str(weights), "-o", str(out)]) == 0
    with np.load(out) as z:
        assert str(z["perception"]) == "learned" and z["p"].sum() == pytest.approx(1.0)
    assert (tmp_path / "occ.png").stat().st_size > 1000
    capsys.readouterr()
    assert main(["occupancy", str(scene), "--weights", str(weights), "-o", str(out)]) == 2
    assert "--weights is for --perception learned" in capsys.readouterr().err
    bad = tmp_path / "bad.pt"
    bad.write_bytes(b"junk")
    assert main(["search", str(scene), "--perception", "learned", "--weights", str(bad)]) == 2
    assert "not a readable weights file" in capsys.readouterr().err


def test_cli_train_and_evaluate(tmp_path: Path, data: Path, capsys) -> None:
    out = tmp_path / "m.pt"
    assert main(["train", "--data", str(data), "--out", str(out), "--epochs", "1",
                 "--batch-size", "4", "--no-progress"]) == 0
    text = capsys.readouterr().out
    assert "epoch 1/1" in text and "validation: IoU" in text
    _, _, meta = load(out)
    assert meta["command"].startswith("laxray train") or meta["command"] == "laxray train"
    assert main(["evaluate", "--data", str(data / "val"), "--weights", str(out)]) == 0
    assert "IoU" in capsys.readouterr().out
    assert main(["train", "--data", str(tmp_path), "--out", str(out)]) == 2
    assert "neither a dataset" in capsys.readouterr().err


def test_cli_without_torch_says_how_to_install(tmp_path: Path) -> None:
    scene = tmp_path / "s.json"
    assert main(["scene", "--occluders", "2", "--seed", "0", "-o", str(scene)]) == 0
    code = ("import sys; sys.modules['torch'] = None\n"
            "from laxray.cli import main\n"
            f"sys.exit(main(['search', {str(scene)!r}, '--perception', 'learned']))\n")
    r = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True)
    assert r.returncode == 2, r.stderr
    assert "pip install" in r.stderr and "Traceback" not in r.stderr


def test_shipped_weights_are_small_and_load_safely() -> None:
    from laxray.perception.learned import DEFAULT_WEIGHTS

    assert DEFAULT_WEIGHTS.is_file() and DEFAULT_WEIGHTS.stat().st_size <= 10 * 2**20
    blob = torch.load(DEFAULT_WEIGHTS, weights_only=True)
    assert blob["meta"]["command"].startswith("laxray train")
    model, _, meta = load(DEFAULT_WEIGHTS)
    assert meta["val"]["iou"] >= 0.79  # the paper's validation IoU, as recorded by training


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_shipped_network_agrees_with_exact_occupancy(seed: int) -> None:
    from laxray.perception.belief import ExactPerception

    scene = generate_scene(5, 100 + seed)  # the paper's scenes: the target starts hidden
    obs = render(scene).without_truth()
    exact = ExactPerception().update(obs).p
    learned = LearnedPerception().update(obs).p
    # most of the network's mass lies where the exact distribution says the target can be
    assert learned[exact > 0].sum() > 0.7
    both = np.minimum(exact / exact.max(), learned / learned.max()).sum()
    either = np.maximum(exact / exact.max(), learned / learned.max()).sum()
    assert both / either > 0.3


def test_learned_perception_puts_no_mass_on_the_bare_shelf() -> None:
    from laxray.perception.occupancy import bare_shelf_pixels

    scene = generate_scene(6, 300)
    obs = render(scene).without_truth()
    bare = bare_shelf_pixels(obs.depth, obs.camera, obs.shelf, 0.005, obs.target_mask)
    raw = LearnedPerception(bare_shelf=False).update(obs).p
    assert raw[bare].sum() > 0  # the network, trained on plain pose counts, puts mass there
    perc = LearnedPerception()
    p = perc.update(obs).p
    assert p.sum() == pytest.approx(1.0) and not p[bare].any()
    np.testing.assert_allclose(perc.occupancy(obs), p)
    # batched predictions are zeroed the same way, each on its own image
    shifted = obs.depth.copy()
    shifted[bare] -= 0.05  # something stands in front of the shelf there now
    from dataclasses import replace

    other = replace(obs, depth=shifted)
    many = perc.update_many([obs, other], None)
    np.testing.assert_allclose(many[0].p, p, rtol=1e-4, atol=1e-9)  # batch rounding
    assert many[1].p[bare].sum() > 0
