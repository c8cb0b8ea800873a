"""REVEAL's learned risk: features, the logistic model, its training data and command."""

from __future__ import annotations

import json
from itertools import product
from pathlib import Path

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from hypothesis.extra.numpy import arrays

from laxray import generate_scene, render
from laxray.cli import main
from laxray.learn.risk import RiskSpec, label_scene
from laxray.perception.belief import ExactPerception
from laxray.policy.actions import body_views
from laxray.policy.reveal import Reveal
from laxray.policy.risk import (
    DEFAULT_FEATURES,
    FEATURES,
    SHIPPED_RISK,
    SHIPPED_SHOWN,
    RiskModel,
    auc,
    fit_risk,
    push_features,
    shipped_risk_model,
    shipped_shown_model,
)
from laxray.policy.sweeps import guessed_sweep

N = len(FEATURES)


def state(count: int = 6, seed: int = 3):
    """A policy, an observation and REVEAL's ranking of its pushes."""
    scene = generate_scene(count, seed)
    obs = render(scene).without_truth()
    pol = Reveal(risk=0.0)
    pol.reset(ExactPerception())
    views = body_views(obs)
    actions = pol.options(obs, views)
    table, poses = pol.surviving(obs)
    return pol, obs, views, actions, table, poses, pol.ranked(obs, table, poses, actions, views)


def test_features_of_the_ranked_pushes():
    pol, obs, views, actions, table, poses, ranked = state()
    assert len(ranked) > 4
    x = push_features(obs, table, poses, views, ranked, 0.0, top=4)
    assert x.shape == (4, N) and np.isfinite(x).all()
    col = {n: x[:, i] for i, n in enumerate(FEATURES)}
    assert np.allclose(col["value"], [r[0] for r in ranked[:4]])
    assert np.all(np.diff(col["value"]) <= 1e-12)  # best first
    assert col["value_gap"][0] == 0 and (col["value_gap"] >= 0).all()
    assert (col["reveal_gap"] >= 0).all()
    for name in ("hit_seen", "hit_guess", "reveal", "soft"):
        assert ((col[name] >= 0) & (col[name] <= 1)).all(), name
    assert (col["bodies"] == len(views)).all()
    assert ((col["wall_gap"] > -0.05) & (col["wall_gap"] <= obs.shelf.width)).all()


def test_guessed_sweep_covers_the_body_and_its_move():
    _, obs, views, actions, *_ = state()
    by = {v.label: v for v in views}
    a = next(a for a in actions if not a.group)
    v = by[a.label]
    still = guessed_sweep(obs, a, by, moved=False)
    moving = guessed_sweep(obs, a, by)
    assert still[:, 1].min() == pytest.approx(v.x_min) and still[:, 2].max() == pytest.approx(
        v.x_max)
    assert still[:, 0].min() == pytest.approx(v.y_front)
    assert still[:, 0].max() <= v.y_front + max(v.width, 0.02)
    span = moving[:, 2] - moving[:, 1]
    assert np.allclose(span, (v.x_max - v.x_min) + abs(a.body_shift))


def test_fit_ranks_a_learnable_label():
    rng = np.random.default_rng(0)
    x = rng.normal(size=(2000, N))
    logit = 2.0 * x[:, 6] - 1.5 * x[:, 7] - 2.0
    y = rng.random(2000) < 1 / (1 + np.exp(-logit))
    m = fit_risk(x, y)
    assert auc(y, m.predict(x)) > 0.8
    i6, i7 = FEATURES.index("hit_guess"), FEATURES.index("wall_gap")
    assert m.coef[i6] > 0.5 and m.coef[i7] < -0.5
    assert np.abs(np.delete(m.coef, [i6, i7])).max() < 0.3


def test_a_hidden_layer_learns_what_a_line_cannot():
    rng = np.random.default_rng(1)
    x = rng.normal(size=(3000, N))
    i, j = FEATURES.index("hit_guess"), FEATURES.index("wall_gap")
    # lost when both hints are large, or both small: no single weight per feature ranks that
    logit = 3.0 * x[:, i] * x[:, j] - 2.0
    y = rng.random(3000) < 1 / (1 + np.exp(-logit))
    line = fit_risk(x, y)
    net = fit_risk(x, y, hidden=8, l2=1.0)
    assert net.hidden.shape == (8, N + 1) and net.coef.shape == (8,)
    assert auc(y, line.predict(x)) < 0.6 < 0.8 < auc(y, net.predict(x))
    again = fit_risk(x, y, hidden=8, l2=1.0)
    assert np.array_equal(again.predict(x), net.predict(x))  # seeded: the same fit


def test_a_network_round_trips_through_json(tmp_path: Path):
    rng = np.random.default_rng(2)
    m = RiskModel(rng.normal(size=N), rng.uniform(0.5, 2, N), rng.normal(size=4), 0.3,
                  hidden=rng.normal(size=(4, N + 1)))
    back = RiskModel.load(m.save(tmp_path / "net.json"))
    x = rng.normal(size=(5, N))
    assert np.array_equal(back.hidden, m.hidden) and np.array_equal(back.predict(x),
                                                                    m.predict(x))
    with pytest.raises(ValueError, match="hidden weights must be"):
        RiskModel(np.zeros(N), np.ones(N), np.zeros(4), 0.0, hidden=np.zeros((4, N)))
    with pytest.raises(ValueError, match="coef must hold 4"):
        RiskModel(np.zeros(N), np.ones(N), np.zeros(N), 0.0, hidden=np.zeros((4, N + 1)))
    with pytest.raises(ValueError, match="hidden units must be >= 0"):
        fit_risk(rng.normal(size=(10, N)), np.r_[np.zeros(5), np.ones(5)], hidden=-1)


def test_fit_refuses_bad_data():
    x = np.zeros((10, N))
    with pytest.raises(ValueError, match="both lost and not-lost"):
        fit_risk(x, np.zeros(10))
    with pytest.raises(ValueError, match=f"rows of {N} features"):
        fit_risk(np.zeros((10, 3)), np.r_[np.zeros(5), np.ones(5)])


@settings(max_examples=30, deadline=None)
@given(st.lists(st.tuples(st.booleans(), st.integers(0, 5)), min_size=2, max_size=40))
def test_auc_is_the_share_of_ordered_pairs(pairs):
    y = np.array([p[0] for p in pairs])
    s = np.array([p[1] for p in pairs], float)
    pos, neg = s[y], s[~y]
    if len(pos) == 0 or len(neg) == 0:
        assert np.isnan(auc(y, s))
        return
    brute = np.mean([1.0 if a > b else 0.5 if a == b else 0.0 for a, b in product(pos, neg)])
    assert auc(y, s) == pytest.approx(brute)


finite = arrays(np.float64, N, elements=st.floats(-1e3, 1e3))


@settings(max_examples=25, deadline=None)
@given(finite, arrays(np.float64, N, elements=st.floats(1e-3, 1e3)), finite,
       st.floats(-10, 10))
def test_model_round_trips_through_json(tmp_path_factory, mean, scale, coef, intercept):
    m = RiskModel(mean, scale, coef, intercept, meta={"rows": 3})
    path = m.save(tmp_path_factory.mktemp("risk") / "m.json")
    back = RiskModel.load(path)
    for name in ("mean", "scale", "coef"):
        assert np.array_equal(getattr(back, name), getattr(m, name))
    assert back.intercept == m.intercept and back.meta == {"rows": 3}
    x = np.zeros((2, N))
    assert np.array_equal(back.predict(x), m.predict(x))


def test_load_names_what_is_wrong(tmp_path: Path):
    with pytest.raises(FileNotFoundError, match="does not exist"):
        RiskModel.load(tmp_path / "none.json")
    bad = tmp_path / "bad.json"
    bad.write_text("{not json")
    with pytest.raises(ValueError, match="not JSON"):
        RiskModel.load(bad)
    d = shipped_risk_model().to_dict()
    d["features"][-1] = "from_a_newer_version"
    new = tmp_path / "new.json"
    new.write_text(json.dumps(d))
    with pytest.raises(ValueError, match="new.json: unknown risk features"):
        RiskModel.load(new)
    d = shipped_risk_model().to_dict()
    del d["coef"]
    with pytest.raises(ValueError, match="not a risk model"):
        RiskModel.from_dict(d)
    with pytest.raises(ValueError, match="scales must be positive"):
        RiskModel(np.zeros(N), np.zeros(N), np.zeros(N), 0.0)


def test_the_shipped_model_says_how_it_was_made():
    m = RiskModel.load(SHIPPED_RISK)
    assert m.features == DEFAULT_FEATURES
    assert m.meta["command"].startswith("laxray train-risk")
    assert m.meta["rows"] > 1000 and 0 < m.meta["lost"] < m.meta["rows"]
    assert 0.5 < m.meta["held_out_auc"] <= 1.0


def test_risk_reranks_reveals_best_pushes():
    pol, obs, views, actions, table, poses, ranked = state()
    assert len({round(r[0], 9) for r in ranked[:6]}) > 1
    plain = Reveal(risk=0.0)
    plain.reset(ExactPerception())
    assert plain.choose(obs, None, actions, views) == ranked[0][3]
    # a model that calls the most valuable push the riskiest: a large weight takes another
    i = FEATURES.index("value")
    coef = np.zeros(N)
    coef[i] = 50.0
    m = RiskModel(np.zeros(N), np.ones(N), coef, -25.0)
    wary = Reveal(risk=10.0, risk_model=m)
    wary.reset(ExactPerception())
    chosen = wary.choose(obs, None, actions, views)
    assert chosen in [r[3] for r in ranked[:6]] and chosen != ranked[0][3]
    # and a model that sees no risk leaves the choice alone
    calm = Reveal(risk=10.0, risk_model=RiskModel(np.zeros(N), np.ones(N), np.zeros(N), -60.0))
    calm.reset(ExactPerception())
    assert calm.choose(obs, None, actions, views) == ranked[0][3]


def test_reveal_checks_its_risk_arguments(tmp_path: Path):
    with pytest.raises(ValueError, match="risk must be >= 0"):
        Reveal(risk=-1)
    with pytest.raises(ValueError, match="risk_top"):
        Reveal(risk_top=0)
    with pytest.raises(FileNotFoundError, match="does not exist"):
        Reveal(risk_model=tmp_path / "missing.json")
    assert Reveal().risk_model is shipped_risk_model()


def test_label_scene_rows_and_labels():
    spec = RiskSpec(seeds=(100,), counts=(6,), scenes=1, top=3)
    x, lost = label_scene(("paper", 100, 6, 0), spec)
    assert x.shape[1] == N and len(x) == len(lost) > 0 and lost.dtype == bool
    x2, lost2 = label_scene(("paper", 100, 6, 0), spec)
    assert np.array_equal(x, x2) and np.array_equal(lost, lost2)


def test_label_scene_searches_the_conditions_scene():
    spec = RiskSpec(seeds=(100,), counts=(6,), scenes=1, top=3,
                    conditions=("paper", "aspect-4:1"))
    assert spec.jobs() == [("paper", 100, 6, 0), ("aspect-4:1", 100, 6, 0)]
    x, _ = label_scene(("paper", 100, 6, 0), spec)
    y, _ = label_scene(("aspect-4:1", 100, 6, 0), spec)
    assert x.shape[1] == y.shape[1] == N
    assert x.shape != y.shape or not np.array_equal(x, y)  # another target: another search


def test_label_scene_searches_with_the_specs_pushes(monkeypatch):
    import laxray.learn.risk as learn_risk

    made = []

    class Recording(Reveal):
        def __init__(self, **kwargs):
            made.append(kwargs)
            super().__init__(**kwargs)

    monkeypatch.setattr(learn_risk, "Reveal", Recording)
    for sweep in (False, True):
        label_scene(("paper", 100, 4, 0), RiskSpec(seeds=(100,), counts=(4,), scenes=1,
                                                    top=2, sweep=sweep))
    assert [k["sweep"] for k in made] == [False, True]
    assert all(k["risk"] == 0.0 for k in made)  # labels come from the value's ranking


def test_spec_refuses_bad_values():
    with pytest.raises(ValueError, match="scenes must be at least 1"):
        RiskSpec(scenes=0)
    with pytest.raises(ValueError, match="occluder counts"):
        RiskSpec(counts=(0,))
    with pytest.raises(ValueError, match="unknown condition 'cube'.*known: paper"):
        RiskSpec(conditions=("cube",))
    for name in ("primesense", "mujoco", "hard"):
        with pytest.raises(ValueError, match="noiseless FOSS"):
            RiskSpec(conditions=(name,))
    with pytest.raises(ValueError, match="repeat"):
        RiskSpec(conditions=("paper", "paper"))


def test_train_risk_command_writes_a_usable_model(tmp_path: Path, capsys):
    out = tmp_path / "risk.json"
    # a few searches whose pushes include lost ones (a model needs both labels; FOSS without
    # the sticky touch loses none in seed 100's first four 6-occluder scenes)
    code = main(["train-risk", "--seeds", "103", "--counts", "8", "--scenes", "4",
                 "--out", str(out), "--workers", "1", "--no-progress"])
    text = capsys.readouterr().out
    assert code == 0, text
    assert f"wrote {out}" in text and "lost" in text
    m = RiskModel.load(out)
    assert m.meta["rows"] > 0 and m.meta["command"].startswith("laxray train-risk")
    assert m.meta["by_condition"] == {"paper": {"rows": m.meta["rows"], "lost": m.meta["lost"]}}
    assert not list(tmp_path.glob("*.part"))


@pytest.mark.parametrize("argv, fragment", [
    (["--out", "{tmp}"], "is a folder"),
    (["--out", "{tmp}/no/such/risk.json"], "does not exist"),
    (["--scenes", "0"], "positive integer"),
    (["--l2", "-1"], "--l2 must be"),
    (["--hidden", "-2"], "--hidden must be"),
    (["--conditions", "cube"], "unknown condition 'cube'"),
    (["--conditions", "primesense"], "noiseless FOSS"),
])
def test_train_risk_command_errors(tmp_path: Path, capsys, argv, fragment):
    argv = [a.replace("{tmp}", str(tmp_path)) for a in argv]
    code = main(["train-risk", "--no-progress", *argv])
    err = capsys.readouterr().err
    assert code == 2 and fragment in err and "Traceback" not in err


def test_train_risk_command_says_when_no_push_was_lost(tmp_path: Path, capsys):
    code = main(["train-risk", "--seeds", "100", "--counts", "2", "--scenes", "1",
                 "--out", str(tmp_path / "r.json"), "--workers", "1", "--no-progress"])
    err = capsys.readouterr().err
    assert code == 2 and "use more scenes" in err
    assert not (tmp_path / "r.json").exists()


def test_the_shipped_shown_model_says_how_it_was_made():
    m = shipped_shown_model()
    assert m.features == DEFAULT_FEATURES and RiskModel.load(SHIPPED_SHOWN).meta == m.meta
    assert m.meta["command"].startswith("laxray train-risk")
    assert "--label shown" in m.meta["command"]
    assert m.meta["spec"]["label"] == "shown"
    assert 0 < m.meta["shown"] < m.meta["rows"]
    assert 0.5 < m.meta["held_out_auc"] <= 1.0


def test_shown_mixes_a_learned_reveal_into_the_ranking():
    pol, obs, views, actions, table, poses, ranked = state()
    plain = Reveal(risk=0.0)
    plain.reset(ExactPerception())
    assert plain.choose(obs, None, actions, views) == ranked[0][3]
    # a shown model that calls the most valuable push the least likely to show the target
    i = FEATURES.index("value")
    coef = np.zeros(N)
    coef[i] = -50.0
    m = RiskModel(np.zeros(N), np.ones(N), coef, 25.0)
    taken = []
    for shown in (0.0, 1.0):
        pol = Reveal(risk=0.0, shown=shown, shown_model=m)
        pol.reset(ExactPerception())
        taken.append(pol.choose(obs, None, actions, views))
    assert taken[0] == ranked[0][3]
    assert taken[1] in [r[3] for r in ranked[:6]] and taken[1] != ranked[0][3]


def test_reveal_checks_its_shown_arguments(tmp_path: Path):
    for bad in (-0.1, 1.5):
        with pytest.raises(ValueError, match=r"shown must be in \[0, 1\]"):
            Reveal(shown=bad)
    with pytest.raises(FileNotFoundError, match="does not exist"):
        Reveal(shown_model=tmp_path / "missing.json")
    assert Reveal().shown_model is shipped_shown_model()


def test_label_scene_labels_what_each_push_shows():
    spec = RiskSpec(seeds=(100,), counts=(6,), scenes=1, top=3, label="shown")
    x, shown = label_scene(("paper", 100, 6, 0), spec)
    assert x.shape[1] == N and len(x) == len(shown) > 0 and shown.dtype == bool
    # the search ends at the first push that shows the target, which is the best-valued one
    assert shown.any()
    with pytest.raises(ValueError, match="unknown label 'found'.*lost, shown"):
        RiskSpec(label="found")


def test_train_risk_command_fits_a_shown_model(tmp_path: Path, capsys):
    out = tmp_path / "shown.json"
    code = main(["train-risk", "--label", "shown", "--seeds", "100", "--counts", "6",
                 "--scenes", "4", "--out", str(out), "--workers", "1", "--no-progress"])
    text = capsys.readouterr().out
    assert code == 0, text
    assert f"wrote {out}" in text and " shown)" in text and "shown_model=" in text
    m = RiskModel.load(out)
    assert m.meta["spec"]["label"] == "shown" and "lost" not in m.meta
    assert m.meta["by_condition"] == {"paper": {"rows": m.meta["rows"],
                                                "shown": m.meta["shown"]}}
    code = main(["train-risk", "--label", "found", "--out", str(out), "--no-progress"])
    assert code == 2 and "invalid choice" in capsys.readouterr().err


def test_lanes_counts_the_ways_in_a_push_parks_a_body_across():
    from dataclasses import replace

    from conftest import box, make_scene

    from laxray.policy.actions import candidates
    from laxray.policy.risk import _lanes_blocked, _open_lanes

    # a body in front on the left, a deeper one right of centre, the target behind it
    scene = make_scene([box(1, -0.15, 0.10, 0.06, 0.06), box(2, 0.05, 0.35, 0.06, 0.06),
                        box(3, 0.05, 0.50, 0.04, 0.04, h=0.05)], 3)
    obs = render(scene).without_truth()
    views = body_views(obs)
    by = {v.label: v for v in views}
    front = next(v for v in views if v.x_max < -0.05)
    deep = next(v for v in views if v.x_min > -0.05)
    lanes = _open_lanes(obs, views)
    assert {lab for lab, _, _ in lanes} == {front.label, deep.label}
    right = next(a for a in candidates(obs, views=views)
                 if a.label == front.label and a.direction == "right")
    # parked across the deeper body's left way in (its seen left side less 1 cm), or short of it
    across = replace(right, distance=deep.x_min - 0.01 - front.x_max + right.approach)
    short = replace(right, distance=0.03 + right.approach)
    assert _lanes_blocked(lanes, across, by) == 1.0
    assert _lanes_blocked(lanes, short, by) == 0.0
    left = next(a for a in candidates(obs, views=views)
                if a.label == front.label and a.direction == "left")
    assert _lanes_blocked(lanes, left, by) == 0.0


def test_a_model_reads_the_features_it_was_fitted_on():
    rng = np.random.default_rng(0)
    x = rng.normal(size=(400, N))
    y = x[:, FEATURES.index("wall_gap")] + 0.3 * rng.normal(size=400) > 0.8
    names = tuple(f for f in FEATURES if f != "lanes")
    part = fit_risk(x, y, features=names)
    assert part.features == names and len(part.coef) == N - 1
    assert fit_risk(x, y, features=DEFAULT_FEATURES).features == DEFAULT_FEATURES
    assert auc(y, part.predict(x)) > 0.8
    # a column it was not fitted on changes nothing
    x2 = x.copy()
    x2[:, FEATURES.index("lanes")] = rng.normal(size=400)
    assert np.array_equal(part.predict(x), part.predict(x2))
    with pytest.raises(ValueError, match="unknown risk features"):
        fit_risk(x, y, features=("value", "nonsense"))


def test_the_lane_features_are_computed_only_for_a_model_that_reads_them():
    from dataclasses import replace as dc_replace

    from laxray.policy.risk import LANE_FEATURES

    pol, obs, views, actions, table, poses, ranked = state()
    cols = [FEATURES.index(f) for f in LANE_FEATURES]
    rest = [i for i in range(N) if i not in cols]
    full = push_features(obs, table, poses, views, ranked, 0.0, top=4)
    bare = push_features(obs, table, poses, views, ranked, 0.0, top=4, lanes=False)
    assert np.isnan(bare[:, cols]).all() and np.array_equal(bare[:, rest], full[:, rest])
    # the shipped models read none of them; a model that does gets them computed
    assert not shipped_risk_model().reads_lanes
    assert np.isnan(Reveal().risk_features(obs, table, poses, views, ranked)[:, cols]).all()
    reader = dc_replace(shipped_risk_model(), features=FEATURES, mean=np.zeros(N),
                        scale=np.ones(N), coef=np.zeros(N))
    assert reader.reads_lanes
    x = Reveal(risk_model=reader).risk_features(obs, table, poses, views, ranked)
    assert np.isfinite(x).all()
