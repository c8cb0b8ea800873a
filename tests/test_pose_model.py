"""The learned pose weights (features, the conditional logit, its training data and command)
and ``posterior``, the endgame that plans with them."""

from __future__ import annotations

import json
from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest
from conftest import box, cyl, make_scene
from hypothesis import given, settings
from hypothesis import strategies as st

from laxray import generate_scene, render
from laxray.cli import main
from laxray.learn.pose import PoseSpec, frames_of_scene, log_gain
from laxray.perception.belief import ExactPerception
from laxray.policy import make_policy
from laxray.policy.actions import body_views, predict
from laxray.policy.pose_model import (
    ALL_FEATURES,
    FEATURES,
    MARGIN_CAP,
    PoseModel,
    fit_pose_model,
    nearest_mask,
    pose_features,
    shipped_pose_model,
)
from laxray.policy.reveal import Reveal
from laxray.policy.risk import shipped_risk_model
from laxray.search import search


def frame(count: int = 6, seed: int = 3):
    """A scene, its first frame, its pose table, surviving poses and bodies."""
    scene = generate_scene(count, seed)
    obs = render(scene).without_truth()
    pol = Reveal()
    pol.reset(ExactPerception())
    table, poses = pol.surviving(obs)
    return scene, obs, table, poses, body_views(obs)


def test_features_are_finite_margins_within_their_range():
    _, obs, table, poses, views = frame()
    x = pose_features(obs, table, poses, views)
    assert x.shape == (len(poses), len(FEATURES)) and np.isfinite(x).all()
    mean, least, near = x[:, 1], x[:, 2], x[:, 3]
    assert (least >= 0).all() and (least <= mean + 1e-12).all()
    assert (mean <= MARGIN_CAP + 1e-12).all()
    assert np.allclose(near, np.minimum(mean, 0.05))
    assert (x[:, 0] <= 0).all()  # the log of the seen-width prior, at most 1
    # a hidden pose lies behind what the frame shows there: some margin, somewhere
    assert mean.max() > 0.01
    assert pose_features(obs, table, poses[:0], views).shape == (0, len(FEATURES))


def test_place_features_say_where_the_pose_stands_after_the_view_features():
    _, obs, table, poses, views = frame()
    x = pose_features(obs, table, poses, views, ALL_FEATURES)
    assert x.shape == (len(poses), len(ALL_FEATURES)) and np.isfinite(x).all()
    assert np.array_equal(x[:, :len(FEATURES)], pose_features(obs, table, poses, views))
    at = table.poses[poses]
    depth, side = x[:, ALL_FEATURES.index("depth")], x[:, ALL_FEATURES.index("side")]
    assert np.allclose(depth, at[:, 1] / obs.shelf.depth) and (depth > 0).all()
    assert np.allclose(side, np.abs(at[:, 0]) / (obs.shelf.width / 2)) and (side < 1).all()
    assert np.allclose(x[:, ALL_FEATURES.index("depth2")], depth ** 2)
    assert np.allclose(x[:, ALL_FEATURES.index("side2")], side ** 2)
    # any subset, in the order asked
    assert np.array_equal(pose_features(obs, table, poses, views, ("side", "prior")),
                          x[:, [ALL_FEATURES.index("side"), 0]])
    with pytest.raises(ValueError, match="unknown pose features"):
        pose_features(obs, table, poses, views, ("prior", "height"))


def test_shipped_place_model_reads_where_the_pose_stands_and_tells_more():
    """On first frames of the design seed 7 (not fitted on), the model that also reads where
    each pose stands gives the true target more probability, on the mean log, than the
    shipped view-only model (both fitted on the same searches)."""
    place, view = shipped_pose_model(place=True), shipped_pose_model()
    assert place.features == ALL_FEATURES and view.features == FEATURES
    frames_place, frames_view = [], []
    for i in range(8):
        scene, obs, table, poses, views = frame(6, 7000 + i)
        m = nearest_mask(table, poses, scene.target.center)
        frames_place.append((pose_features(obs, table, poses, views, ALL_FEATURES), m))
        frames_view.append((pose_features(obs, table, poses, views), m))
    assert log_gain(place, frames_place) > log_gain(view, frames_view) > 0


def test_pixels_where_the_target_is_seen_count_as_not_hiding_it():
    _, obs, table, poses, views = frame()
    x = pose_features(obs, table, poses, views)
    everywhere = np.ones_like(obs.target_mask, dtype=bool)
    seen = pose_features(replace(obs, target_mask=everywhere), table, poses, views)
    assert np.allclose(seen[:, 1:3], MARGIN_CAP)
    assert np.allclose(seen[:, 0], x[:, 0])  # the prior does not read the target mask


def test_the_fit_finds_the_feature_that_marks_the_true_pose():
    rng = np.random.default_rng(0)
    frames = []
    for _ in range(60):
        x = rng.normal(size=(40, len(FEATURES)))
        p = np.exp(2.0 * x[:, 1])
        m = np.zeros(40, bool)
        m[rng.choice(40, p=p / p.sum())] = True
        frames.append((x, m))
    model = fit_pose_model(frames)
    assert model.weights[1] > 1.0 and np.abs(model.weights[[0, 2, 3]]).max() < 0.6
    assert log_gain(model, frames) > 0.3
    with pytest.raises(ValueError, match="at least one pose"):
        fit_pose_model([(np.zeros((3, len(FEATURES))), np.zeros(3, bool))])


def test_model_round_trips_and_refuses_what_it_cannot_read(tmp_path: Path):
    m = PoseModel(np.zeros(len(FEATURES)), np.ones(len(FEATURES)),
                  np.arange(len(FEATURES), dtype=float), meta={"note": "x"})
    path = tmp_path / "pose.json"
    m.save(path)
    back = PoseModel.load(path)
    assert np.array_equal(back.weights, m.weights) and back.meta == {"note": "x"}
    d = json.loads(path.read_text())
    d["features"] = ["a", "b", "c", "d"]
    path.write_text(json.dumps(d))
    with pytest.raises(ValueError, match="this version needs"):
        PoseModel.load(path)
    path.write_text("{")
    with pytest.raises(ValueError, match="not JSON"):
        PoseModel.load(path)
    with pytest.raises(FileNotFoundError, match="does not exist"):
        PoseModel.load(tmp_path / "none.json")
    with pytest.raises(ValueError, match="scale must be positive"):
        PoseModel(np.zeros(4), np.zeros(4), np.zeros(4))


def test_shipped_model_weighs_the_true_pose_above_the_mean():
    """On scenes of a root seed it was not fitted on (the design seed 7), the poses at the true
    target weigh more than the surviving poses do on the mean, in most first frames."""
    model = shipped_pose_model()
    above = []
    for i in range(8):
        scene, obs, table, poses, views = frame(6, 7000 + i)
        w = model.weights_of(obs, table, poses, views)
        m = nearest_mask(table, poses, scene.target.center)
        above.append(w[m].mean() > w.mean())
    assert sum(above) >= 6


def test_reveal_weighs_its_poses_with_the_learned_model():
    _, obs, table, poses, views = frame()
    pol = Reveal(learned_poses=True)
    pol.reset(ExactPerception())
    views, actions = pol.feasible(obs)
    table, poses = pol.surviving(obs)
    pol.ranked(obs, table, poses, actions, views)
    w = pol._weights[poses]
    assert w.max() == pytest.approx(1.0) and (w > 0).all() and w.min() < 0.5
    assert (np.delete(pol._weights, poses) == 0).all()


def test_training_frames_mark_poses_at_the_true_target():
    frames = frames_of_scene(("paper", 100, 4, 0), PoseSpec(seeds=(100,), counts=(4,),
                                                            scenes=1))
    assert frames
    for x, m in frames:
        assert x.shape == (len(m), len(FEATURES)) and m.any()


def test_train_pose_command_writes_a_usable_model(tmp_path: Path, capsys):
    out = tmp_path / "pose.json"
    code = main(["train-pose", "--seeds", "100", "101", "--counts", "4", "--scenes", "3",
                 "--out", str(out), "--workers", "1", "--no-progress"])
    text = capsys.readouterr().out
    assert code == 0, text
    assert f"wrote {out}" in text and "held out" in text
    m = PoseModel.load(out)
    assert m.meta["frames"] > 0 and m.meta["command"].startswith("laxray train-pose")
    assert np.isfinite(m.meta["held_out_log_gain"])
    assert not list(tmp_path.glob("*.part"))
    Reveal(learned_poses=True, pose_model=out).pose_model.weights  # noqa: B018
    place = tmp_path / "pose-place.json"
    assert main(["train-pose", "--place", "--seeds", "100", "101", "--counts", "4",
                 "--scenes", "3", "--out", str(place), "--workers", "1", "--no-progress"]) == 0
    m = PoseModel.load(place)
    assert m.features == ALL_FEATURES and m.meta["spec"]["place"] is True


@pytest.mark.parametrize("argv, fragment", [
    (["--out", "{tmp}"], "is a folder"),
    (["--out", "{tmp}/no/such/pose.json"], "does not exist"),
    (["--scenes", "0"], "positive integer"),
    (["--l2", "-1"], "--l2 must be"),
    (["--conditions", "cube"], "unknown condition 'cube'"),
    (["--conditions", "mujoco"], "changes the world"),
])
def test_train_pose_command_errors(tmp_path: Path, capsys, argv, fragment):
    argv = [a.replace("{tmp}", str(tmp_path)) for a in argv]
    code = main(["train-pose", "--no-progress", *argv])
    err = capsys.readouterr().err
    assert code == 2 and fragment in err and "Traceback" not in err


def test_posterior_is_the_endgame_with_learned_pose_weights():
    pol = make_policy("posterior")
    assert pol.name == "posterior" and pol.learned_poses and pol.weighted_risk
    assert pol.risk_model is shipped_risk_model(True)
    assert Reveal().risk_model is shipped_risk_model(False)
    with pytest.raises(ValueError, match="pose_temper"):
        Reveal(pose_temper=0.0)


def test_posterior_seeded_decisions_repeat_exactly():
    scene = generate_scene(8, 11)
    first = search(scene, make_policy("posterior", poses=10**6, samples=4, seed=3))
    again = search(scene, make_policy("posterior", poses=10**6, samples=4, seed=3))
    assert first.actions == again.actions and first.success == again.success


@settings(max_examples=8, deadline=None)
@given(st.integers(0, 100_000), st.sampled_from([2, 4, 6, 8]))
def test_posterior_reads_only_the_observation_and_never_covers_a_revealed_target(seed, n):
    scene = generate_scene(n, seed, max_visible=0.6)
    obs = render(scene).without_truth()
    assert obs.amodal_mask is None
    perc = ExactPerception()
    pol = make_policy("posterior", poses=10**6, samples=4, top=4)
    pol.reset(perc)
    a = pol.decide(obs, perc.update(obs))
    if a is not None:
        assert predict(obs, a).target_mask.sum() >= obs.target_mask.sum()


def test_posterior_with_no_feasible_push_is_none_not_an_error():
    s = make_scene([cyl(1, 0.0, 0.3, r=0.29, h=0.1), box(2, 0.25, 0.56, sx=0.07, sy=0.07,
                                                            h=0.07)], target_id=2)
    obs = render(s).without_truth()
    perc = ExactPerception()
    pol = make_policy("posterior")
    pol.reset(perc)
    assert pol.decide(obs, perc.update(obs)) is None
