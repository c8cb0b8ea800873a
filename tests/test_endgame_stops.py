"""``endgame-stops``: endgame-sweep with the plate's load planned and stops read as the target;
``endgame-poses``: the same with the learned pose weights.

The properties every policy has (seeded decisions repeat, only the observation is read, no
feasible push is None) are tests/test_endgame.py's, run for each registered endgame policy."""

from __future__ import annotations

from laxray.policy import make_policy


def test_it_is_endgame_sweep_with_carry_and_stop_poses():
    pol = make_policy("endgame-stops")
    assert pol.name == "endgame-stops" and pol.sweep and pol.carry and pol.stop_poses
    assert not pol.end_sweep and not pol.end_reach
    assert make_policy("endgame-stops", carry=False).carry is False


def test_endgame_poses_is_endgame_stops_with_the_learned_pose_weights():
    pol = make_policy("endgame-poses")
    assert pol.name == "endgame-poses" and pol.sweep and pol.carry and pol.stop_poses
    assert pol.learned_poses and not pol.weighted_risk
    # with the features unweighted it ranks with the sweep's risk model, as endgame-stops does
    assert pol.risk_model is make_policy("endgame-stops").risk_model
