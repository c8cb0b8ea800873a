"""The widened push set (chains, shorter pushes, shallow insertion) and the REVEAL policy."""

from __future__ import annotations

import numpy as np
import pytest
from conftest import box, make_scene
from hypothesis import given, settings
from hypothesis import strategies as st

from laxray import generate_scene, push, render
from laxray.perception.belief import ExactPerception
from laxray.policy import candidates, make_policy, predict
from laxray.policy.actions import body_views
from laxray.policy.options import push_options
from laxray.policy.reveal import Reveal
from laxray.search import search


def touching_pair():
    """Boxes 1 and 2 side by side 5 mm apart, the target behind them, room on the right."""
    return make_scene([box(1, -0.05, 0.25), box(2, 0.005, 0.25), box(3, -0.02, 0.45, sx=0.07,
                                                                     sy=0.07, h=0.07)], 3)


def test_a_touching_pair_is_pushed_together():
    obs = render(touching_pair()).without_truth()
    paper = {(a.label, a.direction) for a in candidates(obs)}
    assert (1, "right") not in paper  # its neighbour is 5 mm away: no room for the paper
    chain = [a for a in push_options(obs) if a.label == 1 and a.direction == "right"]
    assert chain and all(a.group == (2,) for a in chain)
    a = max(chain, key=lambda a: a.distance)
    s2, r = push(touching_pair(), None, a.direction, a.distance, start=a.start)
    assert set(r.moved) == {1, 2}
    shift2 = s2.body(2).center[0] - touching_pair().body(2).center[0]
    assert shift2 == pytest.approx(a.body_shift, abs=0.01)
    # the prediction moves both bodies' pixels
    pred = predict(obs, a)
    for label in (1, 2):
        before = np.flatnonzero((obs.segmentation == label).any(axis=0))
        after = np.flatnonzero((pred.segmentation == label).any(axis=0))
        assert after.mean() > before.mean() + 10


def test_every_push_is_also_offered_shorter():
    obs = render(touching_pair()).without_truth()
    by = {}
    for a in push_options(obs):
        by.setdefault((a.label, a.direction), []).append(abs(a.body_shift))
    lengths = by[(2, "left")]  # with body 1 carried along
    assert len(lengths) == 2
    assert min(lengths) == pytest.approx(0.5 * max(lengths), rel=0.05)


def test_a_neighbour_beside_the_edge_gets_a_shallow_blade():
    # body 2 stands just left of body 1, its front 3 cm behind body 1's: a blade inserted to
    # body 1's mid-depth would touch it, one inserted just past body 1's front does not
    s = make_scene([box(1, 0.0, 0.3, sx=0.08, sy=0.08), box(2, -0.068, 0.33, sx=0.04, sy=0.08),
                    box(3, 0.2, 0.55, h=0.07)], 3)
    obs = render(s).without_truth()
    deep = {(a.label, a.direction) for a in push_options(obs, insertions=(0.5,))}
    assert (1, "right") not in deep
    shallow = [a for a in push_options(obs) if a.label == 1 and a.direction == "right"]
    assert shallow
    v = next(v for v in body_views(obs) if v.label == 1)
    assert v.y_front < shallow[0].start[1] < v.y_front + 0.5 * v.width
    s2, r = push(s, None, "right", shallow[0].distance, start=shallow[0].start)
    assert r.moved == (1,) and r.stopped_by != "refused"


def test_options_are_refused_without_segmentation():
    obs = render(touching_pair()).without_truth()
    from dataclasses import replace

    with pytest.raises(ValueError, match="segmentation"):
        push_options(replace(obs, segmentation=None))


def test_registry_and_arguments():
    assert make_policy("reveal").name == "reveal"
    assert make_policy("reveal-3").horizon == 3
    assert make_policy("reveal-1").name == "reveal-1"
    with pytest.raises(ValueError, match="horizon"):
        Reveal(horizon=0)
    with pytest.raises(ValueError, match="discount"):
        Reveal(discount=0.0)
    with pytest.raises(ValueError, match="beam"):
        Reveal(beam=0)
    with pytest.raises(ValueError, match="max_group"):
        Reveal(max_group=0)


def test_max_group_bounds_the_chains():
    obs = render(touching_pair()).without_truth()
    views = body_views(obs)
    pair = Reveal().options(obs, views)
    assert any(a.group for a in pair)
    assert Reveal(max_group=2).options(obs, views) == pair
    # one body per push: the pair stands too close for either to go alone
    assert Reveal(max_group=1).options(obs, views) == Reveal(chains=False).options(obs, views)
    assert not any(a.group for a in Reveal(max_group=1).options(obs, views))


def test_reveal_pushes_the_body_in_front_of_the_target():
    # the target hides behind body 1 only; body 2 is off to the side
    s = make_scene([box(1, 0.0, 0.2, sx=0.09, sy=0.05), box(2, -0.22, 0.2),
                    box(3, 0.0, 0.4, sx=0.07, sy=0.07, h=0.07)], 3)
    ep = search(s, "reveal")
    assert ep.success and ep.steps == 1
    assert ep.actions[0]["label"] == 1


@settings(max_examples=25)
@given(st.integers(0, 100_000), st.sampled_from([2, 4, 6, 8]))
def test_reveal_never_covers_a_revealed_target(seed, n):
    scene = generate_scene(n, seed, max_visible=0.6)
    obs = render(scene).without_truth()
    perc = ExactPerception()
    pol = make_policy("reveal")
    pol.reset(perc)
    a = pol.decide(obs, perc.update(obs))
    if a is not None:
        assert predict(obs, a).target_mask.sum() >= obs.target_mask.sum()


def test_reveal_finds_targets_and_is_deterministic():
    eps = [search(generate_scene(6, 800 + k), "reveal") for k in range(6)]
    assert sum(e.success for e in eps) >= 5
    again = search(generate_scene(6, 800), "reveal")
    assert again.actions == eps[0].actions


def test_collision_test_against_a_brute_force_sampling():
    from laxray.policy.sweeps import _collisions

    rng = np.random.default_rng(3)
    poses = np.column_stack([rng.uniform(-0.2, 0.2, 300), rng.uniform(0.1, 0.5, 300),
                             rng.uniform(0, np.pi, 300)])
    seg = np.array([[0.3, -0.1, 0.05], [0.2, 0.1, 0.12]])
    got = _collisions(poses, np.arange(300), 0.035, 0.02, seg)
    for k, (x, y, yaw) in enumerate(poses):
        c, s = np.cos(yaw), np.sin(yaw)
        hit = False
        for sy, x0, x1 in seg:
            xs = np.linspace(x0, x1, 2000)
            u = c * (xs - x) + s * (sy - y)
            w = -s * (xs - x) + c * (sy - y)
            hit |= bool(((np.abs(u) <= 0.035) & (np.abs(w) <= 0.02)).any())
        assert got[k] == hit


def test_a_solid_sweep_keeps_the_points_above_the_target():
    from laxray.policy.sweeps import push_sweep

    # a tall box (0.2 m high, 0.1 m to 0.3 m deep) in front of a low target (0.07 m): most
    # of its seen points, its top's among them, stand above the target's height
    s = make_scene([box(1, 0.0, 0.2, sx=0.1, sy=0.2, h=0.2),
                    box(2, 0.15, 0.45, sx=0.07, sy=0.07, h=0.07)], target_id=2)
    obs = render(s).without_truth()
    views = {v.label: v for v in body_views(obs)}
    a = next(a for a in push_options(obs) if a.label == 1 and a.direction == "right")
    low, full = push_sweep(obs, a, views), push_sweep(obs, a, views, floor=True)
    assert len(full) > len(low)
    # the top's points reach back towards the box's far side: only the floor sweep has them
    assert full[:, 0].max() > 0.25 > low[:, 0].max()
    # and they sweep the way of the push, past the box's seen x range
    body = full[full[:, 0] > 0.25]
    assert (body[:, 2] >= views[1].x_max + 0.01).all()
    assert Reveal(collisions=True, solid_sweep=True).solid_sweep


def test_the_sweep_option_packs_the_row_short_of_the_wall():
    obs = render(touching_pair()).without_truth()
    sweeps = [a for a in push_options(obs, sweep=True) if a.shifts]
    assert sweeps
    a = next(a for a in sweeps if a.label == 1 and a.direction == "right")
    assert a.group == (2,) and len(a.shifts) == 2
    # body 1 first closes the 5 mm gap, then both move on together
    assert a.shifts[0] > a.shifts[1] > 0
    v2 = next(v for v in body_views(obs) if v.label == 2)
    assert v2.x_max + a.shifts[1] < 0.3 - 0.01  # a blade's width is left at the wall
    s2, r = push(touching_pair(), None, a.direction, a.distance, start=a.start)
    assert set(r.moved) == {1, 2} and r.stopped_by == "completed"


def test_a_sweep_margin_keeps_that_much_more_from_the_wall():
    obs = render(touching_pair()).without_truth()

    def sweep(**kw):
        return next(a for a in push_options(obs, sweep=True, **kw)
                    if a.shifts and a.label == 1 and a.direction == "right")

    a, b = sweep(), sweep(sweep_margin=0.03)
    assert b.distance == pytest.approx(a.distance - 0.03)
    assert b.shifts == pytest.approx([m - 0.03 for m in a.shifts])
    # REVEAL passes its own on to its push set
    views = body_views(obs)
    far = [max(a.distance for a in Reveal(sweep=True, sweep_margin=m).options(obs, views)
               if a.shifts and a.label == 1 and a.direction == "right") for m in (0.0, 0.03)]
    assert far[1] == pytest.approx(far[0] - 0.03)


def test_variants_run():
    scene = generate_scene(4, 21)
    for kw in ({"sweep": True, "collisions": True}, {"memory": False, "fractions": (1.0, 0.5)},
               {"chains": False, "fractions": (1.0,), "insertions": (0.5,)}):
        ep = search(scene, Reveal(**kw), max_steps=3)
        assert ep.steps <= 3 and ep.end in ("revealed", "budget", "no-action")


def test_the_default_is_the_same_policy_everywhere(tmp_path, capsys):
    from laxray.bench import DEFAULT_POLICIES, ResultStore
    from laxray.cli import main
    from laxray.policy import available
    from laxray.policy.base import DEFAULT_POLICY

    assert DEFAULT_POLICY == "endgame-poses"
    assert make_policy("default").name == DEFAULT_POLICY and "default" in available()
    assert "reveal" in DEFAULT_POLICIES and DEFAULT_POLICY in DEFAULT_POLICIES
    out = tmp_path / "b"
    argv = ["benchmark", "--policies", "default", "--counts", "2", "--scenes", "1", "--out",
            str(out), "--workers", "1", "--no-progress"]
    assert main(argv) == 0
    assert f"| occluders | {DEFAULT_POLICY} |" in capsys.readouterr().out
    assert [r["policy"] for r in ResultStore(out).records()] == [DEFAULT_POLICY]


def test_a_non_square_target_is_enumerated_at_the_squares_rotation_step():
    from laxray.camera import Camera
    from laxray.perception.occupancy import DEFAULT_GRID, GridSpec, pose_table, turn_matched
    from laxray.scene import Shelf
    from laxray.sim.generate import target_size_from_aspect

    cube = (0.07, 0.07, 0.07)
    assert turn_matched(None, cube) == DEFAULT_GRID  # the paper's scenes: the same poses
    thin = target_size_from_aspect("1:2")
    grid = turn_matched(DEFAULT_GRID, thin)
    assert grid == GridSpec(DEFAULT_GRID.nx, DEFAULT_GRID.ny, 2 * DEFAULT_GRID.nrot)
    cam = Camera.default()
    empty = lambda t: float((np.diff(t.core_start) == 0).mean())  # noqa: E731
    # on the paper's grid most poses of a 1:2 box have no core: nothing seen rules them out
    assert empty(pose_table(cam, Shelf(), thin, DEFAULT_GRID)) > 0.5
    assert empty(pose_table(cam, Shelf(), thin, grid)) < 0.05
    obs = render(generate_scene(4, 3, target_aspect="1:2")).without_truth()
    table, _ = Reveal().surviving(obs)
    assert len(table) == grid.size
    table, _ = Reveal(turn_step=False).surviving(obs)
    assert len(table) == DEFAULT_GRID.size


def test_background_memory_fills_a_vacated_pixel_with_what_an_earlier_frame_saw():
    # frame 1: a short box in front on the left, a tall box behind on the right; the front box
    # is pushed right, in front of the tall one (frame 2); moving it back should uncover the
    # tall box again, not the empty shelf
    from laxray.policy.actions import Action
    from laxray.policy.memory import BackgroundMemory

    s1 = make_scene([box(1, -0.1, 0.2, sx=0.08, sy=0.08, h=0.2),
                     box(2, 0.1, 0.4, sx=0.1, sy=0.1, h=0.25),
                     box(3, 0.25, 0.5, h=0.07)], 3)
    obs1 = render(s1).without_truth()
    right = max((a for a in candidates(obs1, max_distance=0.2)
                 if a.label == 1 and a.direction == "right"), key=lambda a: a.distance)
    s2, _ = push(s1, None, right.direction, right.distance, start=right.start)
    obs2 = render(s2).without_truth()
    pol = Reveal(background_memory=True)
    pol.reset(ExactPerception())
    views1 = pol.feasible(obs1)[0]
    pol.remember(right, views1)
    views2 = pol.feasible(obs2)[0]
    behind = pol.behind(obs2)
    assert behind is not None and pol.behind(obs1) is None
    # the pixels the front box now covers of the tall one remember the tall one's depth
    covered = (obs2.segmentation == 1) & (obs1.segmentation == 2)
    assert covered.sum() > 50
    assert np.allclose(behind[covered], obs1.depth[covered], atol=1e-6)
    # the box's own old surface was swept away: not remembered
    assert not np.isfinite(behind[(obs1.segmentation == 1) & (obs2.segmentation != 1)]).any()
    v = next(v for v in views2 if v.label == 1)
    back = Action(1, "left", right.body_shift + 0.005, (v.x_max + 0.01, right.start[1]), 0.005)
    bare, remembered = predict(obs2, back, v), predict(obs2, back, v, background=behind)
    gone = (obs2.segmentation == 1) & (remembered.segmentation != 1) & covered
    assert gone.sum() > 50
    # without the memory the vacated pixels show the empty shelf (deeper than the tall box),
    # with it the tall box, as the simulator would show after the push back
    s3, _ = push(s2, None, back.direction, back.distance, start=back.start)
    real = render(s3)
    assert (bare.depth[gone] > real.depth[gone] + 0.05).mean() > 0.9
    assert np.median(np.abs(remembered.depth[gone] - real.depth[gone])) < 0.005
    # a memory that has seen nothing changes nothing
    empty = BackgroundMemory().observe(obs2)
    assert np.array_equal(predict(obs2, back, v, background=empty).depth, bare.depth)


def test_background_memory_advance_remembers_what_is_covered_and_forgets_what_is_seen():
    from laxray.policy.memory import advance

    nan = np.nan
    before = np.array([[1.0, 1.0, 0.5, nan]], np.float32)
    after = np.array([[0.5, 1.0, 0.5, 0.4]], np.float32)
    memory = np.array([[nan, 0.8, 0.9, 0.7]], np.float32)
    out, lab = advance(memory, before, after, 0.01, np.array([[0, 4, 5, 6]]),
                       np.array([[2, 0, 3, 0]]))
    # covered: the earlier frame's surface; seen through (0.8 < 1.0): forgotten; still behind
    # the same front: kept; no earlier reading but a memory behind: kept
    assert np.allclose(out, [[1.0, nan, 0.9, 0.7]], equal_nan=True)
    assert lab.tolist() == [[2, 0, 5, 6]]


def test_extra_obstacle_points_shorten_a_push():
    s = make_scene([box(1, -0.1, 0.25), box(2, 0.2, 0.5, h=0.07)], 2)
    obs = render(s).without_truth()
    free = max(a.distance for a in push_options(obs) if a.label == 1 and a.direction == "right")
    wall = np.array([[0.0, 0.26, 0.05]])  # a remembered surface 7.5 cm right of the box's edge
    short = max(a.distance for a in push_options(obs, extra=(wall, np.array([-2])))
                if a.label == 1 and a.direction == "right")
    assert free > 0.15 and short < 0.09


def test_seen_target_counts_the_seen_target_pixels_of_a_pose_behind_its_surface():
    from laxray.policy.reveal import _NOWHERE, _visible_shares

    # the whole target in view, 1.7 cm off the pose grid in depth: the grid poses that
    # survive stand in front of or behind its seen surface
    scene = make_scene([box(1, 0.15, 0.2), box(2, 0.0, 0.31, sx=0.07, sy=0.07, h=0.07)], 2)
    obs = render(scene).without_truth()
    pol = Reveal(seen_target=True)
    table, poses = pol.surviving(obs)
    depth = np.ascontiguousarray(obs.depth, np.float32).ravel()

    def shares(seen):
        return _visible_shares(table.index, table.depth, table.start, poses, depth, 0.005, seen)

    assert len(poses) > 0
    assert (shares(pol._seen(obs)) >= 0.9).all()  # every surviving pose is seen
    assert (shares(_NOWHERE) < 0.9).any()  # the depth test alone: those behind are not
    assert (shares(pol._seen(obs)) >= shares(_NOWHERE)).all()
    assert len(Reveal()._seen(obs)) == 0  # off by default: the depth test alone


def test_blade_pad_keeps_the_blade_off_a_round_bodys_hidden_side():
    from conftest import cyl

    # a wide cylinder 1.8 cm from the right wall: the blade fits beside its seen side, which
    # lies a little inside the true one (the widest point is behind the silhouette)
    scene = make_scene([cyl(1, 0.222, 0.3, r=0.06, h=0.25), box(2, -0.2, 0.5, h=0.07)], 2)
    obs = render(scene).without_truth()
    plain = [a for a in push_options(obs) if a.label == 1 and a.direction == "left"]
    assert plain
    assert plain[0].start[0] - 0.005 - 0.005 < 0.222 + 0.06  # planned beside the seen side
    padded = [a for a in push_options(obs, blade_pad=0.008)
              if a.label == 1 and a.direction == "left"]
    assert not padded  # the padded blade does not fit beside the wall: not offered
    # elsewhere the pad moves the blade out and plans the push longer by as much
    free = {(a.label, a.direction, round(abs(a.body_shift), 6)): a for a in push_options(obs)}
    pad = {(a.label, a.direction, round(abs(a.body_shift), 6)): a
           for a in push_options(obs, blade_pad=0.004)}
    common = free.keys() & pad.keys()
    assert common
    for k in common:
        assert abs(pad[k].start[0] - free[k].start[0]) == pytest.approx(0.004)
        assert pad[k].distance == pytest.approx(free[k].distance + 0.004)
    # so does the push that packs a row against the wall (sweep)
    scene = generate_scene(8, 5)
    obs = render(scene).without_truth()
    rows = {(a.label, a.direction): a for a in push_options(obs, sweep=True) if a.shifts}
    padded = {(a.label, a.direction): a
              for a in push_options(obs, sweep=True, blade_pad=0.004) if a.shifts}
    both = rows.keys() & padded.keys()
    assert both
    for k in both:
        assert padded[k].shifts == rows[k].shifts
        assert padded[k].distance == pytest.approx(rows[k].distance + 0.004)
        assert padded[k].approach == pytest.approx(rows[k].approach + 0.004)
