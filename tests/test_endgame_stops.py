"""``endgame-stops``: endgame-sweep with the plate's load planned and stops read as the target."""

from __future__ import annotations

from conftest import box, cyl, make_scene
from hypothesis import given, settings
from hypothesis import strategies as st

from laxray import generate_scene, render
from laxray.perception.belief import ExactPerception
from laxray.policy import make_policy
from laxray.policy.actions import predict
from laxray.search import search


def test_it_is_endgame_sweep_with_carry_and_stop_poses():
    pol = make_policy("endgame-stops")
    assert pol.name == "endgame-stops" and pol.sweep and pol.carry and pol.stop_poses
    assert not pol.end_sweep and not pol.end_reach
    assert make_policy("endgame-stops", carry=False).carry is False


def test_seeded_decisions_repeat_exactly():
    scene = generate_scene(8, 11)
    first = search(scene, make_policy("endgame-stops", seed=3))
    again = search(scene, make_policy("endgame-stops", seed=3))
    assert first.actions == again.actions and first.success == again.success


@settings(max_examples=6, deadline=None)
@given(st.integers(0, 100_000), st.sampled_from([4, 6, 8]))
def test_it_reads_only_the_observation_and_never_covers_a_revealed_target(seed, n):
    scene = generate_scene(n, seed, max_visible=0.6)
    obs = render(scene).without_truth()
    assert obs.amodal_mask is None
    perc = ExactPerception()
    pol = make_policy("endgame-stops", poses=10**6, samples=4, top=4)
    pol.reset(perc)
    a = pol.decide(obs, perc.update(obs))
    if a is not None:
        assert predict(obs, a).target_mask.sum() >= obs.target_mask.sum()


def test_no_feasible_push_is_none_not_an_error():
    s = make_scene([cyl(1, 0.0, 0.3, r=0.29, h=0.1), box(2, 0.25, 0.56, sx=0.07, sy=0.07,
                                                            h=0.07)], target_id=2)
    obs = render(s).without_truth()
    perc = ExactPerception()
    pol = make_policy("endgame-stops")
    pol.reset(perc)
    assert pol.decide(obs, perc.update(obs)) is None
    assert search(s, "endgame-stops").end == "no-action"
