"""push_options(edge_margin=): more room before the wall where a body's side is not seen."""

from __future__ import annotations

from conftest import box, make_scene

from laxray import render
from laxray.policy.actions import body_views
from laxray.policy.options import push_options, seen_edge


def occluded_row():
    """A box near the left wall (its true left side at x = -0.25), its left part hidden by a
    taller box in front of it; the target far to the right."""
    return make_scene([box(1, -0.20, 0.30, sx=0.10, sy=0.08, h=0.15),
                       box(2, -0.22, 0.10, sx=0.10, sy=0.06, h=0.25),
                       box(3, 0.20, 0.45, sx=0.07, sy=0.07, h=0.07)], 3)


def test_seen_edge_tells_a_silhouette_from_an_occluded_side():
    obs = render(occluded_row()).without_truth()
    v = {b.label: b for b in body_views(obs)}
    assert not seen_edge(obs, v[1], "left")  # the front box stands beside its left side
    assert seen_edge(obs, v[1], "right")
    assert seen_edge(obs, v[2], "left") and seen_edge(obs, v[2], "right")


def test_edge_margin_shortens_only_a_push_towards_a_wall_past_an_unseen_side():
    obs = render(occluded_row()).without_truth()
    views = body_views(obs)

    def longest(margin: float, label: int, direction: str) -> float:
        acts = push_options(obs, views, edge_margin=margin, wall_margin=0.02, max_group=1,
                            fractions=(1.0,))
        return max((a.distance for a in acts if a.label == label and a.direction == direction),
                   default=0.0)

    assert 0 < longest(0.0, 1, "left")
    assert abs(longest(0.01, 1, "left") - (longest(0.0, 1, "left") - 0.01)) < 1e-9
    # a push away from the walls, past the front box's seen side: unchanged
    assert 0 < longest(0.01, 2, "right") == longest(0.0, 2, "right")


def test_edge_pad_moves_the_blade_out_only_beside_an_unseen_side():
    from laxray.bench.conditions import get_condition

    pad = 0.004
    changed = 0
    for seed in range(6):
        obs = render(get_condition("held-out-shapes").scene(8, 1000 + seed)).without_truth()
        views = {v.label: v for v in body_views(obs)}
        plain = push_options(obs, list(views.values()), max_group=1, fractions=(1.0,))
        padded = push_options(obs, list(views.values()), max_group=1, fractions=(1.0,),
                              edge_pad=pad)
        key = {(a.label, a.direction): a for a in padded}
        for a in plain:
            side = "left" if a.direction == "right" else "right"
            b = key.get((a.label, a.direction))
            if seen_edge(obs, views[a.label], side):
                assert b == a  # a seen side: the same push
            elif b is not None:  # the blade goes in that much further out
                assert abs(abs(b.start[0] - a.start[0]) - pad) < 1e-9
                changed += 1
    assert changed > 0
