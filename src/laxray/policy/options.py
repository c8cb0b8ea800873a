"""A wider set of pushes than the paper's: chains of touching bodies, and shorter pushes.

The paper's candidates (:func:`laxray.policy.actions.candidates`) push one body until the depth
image says it would touch something. On a crowded shelf that often leaves no push at all: every
visible body has a neighbour within a centimetre on the side it could go. A blade pushing one
body of a row pushes the row, so here a body whose nearest seen obstacle ahead is another
body within ``touch`` is pushed *together with* that body (and the next one, up to
``max_group`` bodies), as far as the last one can go. Each push is also offered at shorter
distances (``fractions`` of the longest), which can uncover a gap without covering another,
and where a body in front blocks the blade's way in to the usual depth, the blade goes in
less deep.

Everything is computed from the observation (seen points of each segmented body, the target's
visible pixels, the shelf's size); nothing reads the scene.
"""

from __future__ import annotations

import math

import numpy as np

from ..observation import Observation
from .actions import DIRECTIONS, Action, BladeSpec, BodyView, body_views, seen_points


def _nearest_ahead(pts: np.ndarray, owner: np.ndarray, v: BodyView, direction: str,
                   exclude: set[int], clearance: float,
                   back: str = "width") -> tuple[float, int]:
    """Free distance ahead of ``v`` in its depth band, and who stops it (0: the wall).

    The band runs from the body's nearest seen point back by its seen width (``back="width"``:
    a square cuboid or a cylinder is as deep as it is wide) or to its deepest seen point
    (``"seen"``: only what the camera shows of it)."""
    yf = v.y_front
    y_back = (yf + max(v.width, 0.02) if back == "width"
              else float(np.max(v.points[:, 1])) if len(v.points) else yf)
    band = (pts[:, 1] > yf - clearance) & (pts[:, 1] < y_back + clearance)
    band &= ~np.isin(owner, list(exclude))
    if direction == "right":
        ahead = band & (pts[:, 0] > v.x_max - 1e-3)
        if not ahead.any():
            return math.inf, 0
        k = int(np.argmin(np.where(ahead, pts[:, 0], np.inf)))
        return float(pts[k, 0] - v.x_max), int(owner[k])
    ahead = band & (pts[:, 0] < v.x_min + 1e-3)
    if not ahead.any():
        return math.inf, 0
    k = int(np.argmax(np.where(ahead, pts[:, 0], -np.inf)))
    return float(v.x_min - pts[k, 0]), int(owner[k])


def seen_edge(obs: Observation, v: BodyView, side: str, tol: float = 0.005) -> bool:
    """Whether the observation shows ``v``'s ``side`` (``"left"``: its smallest x; ``"right"``)
    as the body's own silhouette: some image row's outermost pixel of the body, within
    ``tol`` metres of the body's extreme on that side, has beside it (in the image, on that
    side) the shelf, a farther surface or the background, not a nearer body, a missing
    reading or the image's edge. False: the body's true side may stand further out."""
    w = obs.depth.shape[1]
    pix = np.asarray(v.pixels)
    if len(pix) == 0 or obs.segmentation is None:
        return False
    r, c = pix // w, pix % w
    order = np.lexsort((c if side == "left" else -c, r))
    rs = r[order]
    outer = order[np.r_[True, rs[1:] != rs[:-1]]]  # each row's outermost pixel
    cn = c[outer] + (-1 if side == "left" else 1)
    ok = (cn >= 0) & (cn < w)
    nb = r[outer][ok] * w + cn[ok]
    seg = np.asarray(obs.segmentation).ravel()
    depth = np.asarray(obs.depth, float).ravel()
    own = depth[pix[outer][ok]]
    nd, nl = depth[nb], seg[nb]
    clear = np.isfinite(nd) & ((nl == 0) | (nl == v.label) | (nd >= own - tol))
    x = v.points[outer[ok], 0]
    extreme = x.min() if side == "left" else x.max()
    return bool((clear & (np.abs(x - extreme) <= tol)).any()) if len(x) else False


def chain_offset(pusher: BodyView, pushed: BodyView) -> float:
    """How far off its centre line ``pushed`` is met by ``pusher``, from what is seen of both.

    Each body's centre depth is estimated as its seen front plus half its seen width (its
    half-depth; exact for a cylinder seen from the front). The offset is the difference of the
    two centre depths over the sum of the half-depths: 0 when the push runs through both
    centres, 1 when the bodies only graze. Pushed along x by a contact whose normal is that far
    off the push, the next body slides away sideways or is left behind: over 763 touching pairs
    of chain pushes on design scenes (root seeds 7 and 33) executed in the MuJoCo world, the
    next body moved at least half as far as planned in 61 to 88 % of the pairs with an offset
    below 0.5, and in 4 to 30 % of those above (docs/worlds.md).
    """
    hp, hq = max(pusher.width, 0.02) / 2, max(pushed.width, 0.02) / 2
    return abs((pusher.y_front + hp) - (pushed.y_front + hq)) / (hp + hq)


def push_options(obs: Observation, views: list[BodyView] | None = None,
                 blade: BladeSpec | None = None, insertions: tuple[float, ...] = (0.5, 0.2),
                 clearance: float = 0.005, min_distance: float = 0.01,
                 max_distance: float = 0.3, touch: float = 0.02, max_group: int = 3,
                 fractions: tuple[float, ...] = (1.0, 0.5), sweep: bool = False,
                 plate: bool = False, hold: float | None = None, apart: str = "drop",
                 wall_margin: float = 0.0,
                 extra: tuple[np.ndarray, np.ndarray] | None = None,
                 blade_pad: float = 0.0, edge_margin: float = 0.0,
                 edge_pad: float = 0.0, wall_clearance: float | None = None,
                 back: str = "width", sweep_margin: float = 0.0,
                 carry: bool = False) -> list[Action]:
    """Every feasible push of a visible body, alone or with the bodies it touches.

    Parameters
    ----------
    obs : Observation
        With a segmentation.
    blade : BladeSpec, optional
        Blade geometry (default :class:`~laxray.policy.actions.BladeSpec`).
    clearance, min_distance, max_distance
        As :func:`laxray.policy.actions.candidates`.
    insertions : tuple of float
        Blade tip depths behind the body's front, as multiples of its visible width, tried in
        order: the first whose way in from the front is clear of every seen point is used
        (a shallower insertion gets past a body standing in front of the edge).
    touch : float
        A body whose nearest seen obstacle ahead is another body closer than this pushes it
        along (the pair is planned as one group).
    max_group : int
        Most bodies in one push.
    fractions : tuple of float
        Distances offered, as shares of the longest feasible one.
    wall_margin : float
        Room left between a body pushed towards a wall and the wall, metres (a blade's width
        and its clearances, 0.02, keeps the body pushable back).
    wall_clearance : float, optional
        What the push keeps from the wall beyond ``wall_margin`` (None: ``clearance``, as from
        a seen body). At 0 a push may end with the body's seen side at the wall; a body whose
        unseen side stands further out is stopped by the wall, as in both worlds.
    plate : bool
        Shorten a push so that the blade's plate, which runs from the open front to its tip,
        stops short of every seen body (and the target's seen pixels) it would otherwise sweep
        along: in front of the pushed body, on the side it goes (both worlds push what the
        plate meets; the predictions move only the planned bodies).
    hold : float, optional
        Plan a chain only where it holds together (:func:`chain_offset`): every next member's
        seen centre depth within ``hold`` of the sum of the two bodies' half-depths of the one
        pushing it; a chain that would come apart is not planned (the pushed body cannot go
        without it). None: chains wherever bodies touch.
    apart : str
        What ``hold`` does with a chain that would come apart: ``"drop"`` does not plan it;
        ``"leave"`` plans the same blade travel with only the members before the first that
        would come apart carried along, the rest predicted to stay where they stand (left
        behind or slid aside, as in the MuJoCo world).
    sweep : bool
        Also offer, for every body and direction, the push all the way: the blade goes on
        until the row it pushes (every seen body met in turn) is packed against the wall, or
        the row meets the target.
    sweep_margin : float
        What such a push keeps from the wall beyond a blade's width, metres: the gaps seen
        between the row's bodies may be narrower than they look (their unseen sides), and the
        row would then end packed against the wall.

    extra : tuple of numpy.ndarray, optional
        Further obstacle points ``(n, 3)`` and their owners (a visible body's label, or a
        negative number for a body not seen now): remembered surfaces
        (:class:`~laxray.policy.memory.BackgroundMemory`) that stop pushes and blades as seen
        points do.
    blade_pad : float
        Metres the blade keeps from the pushed body's seen side beyond ``clearance`` (the
        push is planned that much longer, so the bodies move as far): a body's true side
        can stand past its seen one (a round body's widest point lies behind its silhouette;
        missing or quantised readings shrink it by a pixel), and a blade going in there meets
        the body itself. Where the padded blade no longer fits before the wall, no push.
    edge_margin : float
        Further room, metres, left before the wall when the side of the body that goes
        towards it is not seen as its silhouette (:func:`seen_edge`: a nearer body, a missing
        reading or the image's edge beside it), where its true side may stand further out.
    edge_pad : float
        Added to ``blade_pad`` for a push whose blade goes in beside a side of the body that is
        not seen as its silhouette (:func:`seen_edge`).

    back : str
        How deep a body is taken to be when looking for what stops it: ``"width"`` (as deep
        as its seen width from its nearest seen point) or ``"seen"`` (to its deepest seen
        point: a seen point behind that, such as the face of a target the body stands
        against, does not stop it; what the unseen back then meets is left to whoever judges
        the push on whole scenes).
    carry : bool
        Plan what the blade's plate sweeps along: the plate runs from the open front to its
        tip, so a seen body standing in front of the tip's depth, on the side the push goes,
        is carried from where the plate meets it (in both worlds). Such bodies are added to
        ``action.group`` (counted by ``action.carried``) with the move the plate gives them,
        and a push whose carried body would come within ``wall_margin`` of the wall or meet
        another seen body is shortened to stop there. False: the predictions move only the
        bodies of the pushed row.

    Returns
    -------
    list of Action
        ``action.group`` lists the bodies carried along (empty for one body).
    """
    if apart not in ("drop", "leave"):
        raise ValueError(f"apart must be 'drop' or 'leave', got {apart!r}")
    if back not in ("width", "seen"):
        raise ValueError(f"back must be 'width' or 'seen', got {back!r}")
    views = body_views(obs) if views is None else views
    if not views:
        return []
    blade = blade or BladeSpec()
    by_label = {v.label: v for v in views}
    pts, owner = seen_points(obs, views)
    if extra is not None and len(extra[0]):
        pts = np.concatenate([pts, extra[0]])
        owner = np.concatenate([owner, np.asarray(extra[1], owner.dtype)])
    hw = obs.shelf.width / 2
    t2 = blade.thickness / 2
    wall_clear = clearance if wall_clearance is None else wall_clearance
    out: list[Action] = []
    for v in views:
        for direction in DIRECTIONS:
            pad = blade_pad
            if edge_pad > 0 and not seen_edge(obs, v, "left" if direction == "right" else "right"):
                pad = blade_pad + edge_pad
            xs = (v.x_min - clearance - t2 - pad if direction == "right"
                  else v.x_max + clearance + t2 + pad)
            if not (-hw + t2 <= xs <= hw - t2):
                continue
            # the blade's way in: the deepest insertion whose lane from the front is clear
            y_tip = None
            near = (owner != v.label) & (np.abs(pts[:, 0] - xs) < t2 + clearance)
            for ins in insertions:
                tip = min(v.y_front + ins * max(v.width, 0.02), obs.shelf.depth - 1e-3)
                if not (near & (pts[:, 1] < tip)).any():
                    y_tip = tip
                    break
            if y_tip is None:
                continue
            if sweep:
                a = _sweep(v, direction, xs, y_tip, pts, owner, by_label, hw, clearance,
                           min_distance, blade.thickness + 2 * clearance + sweep_margin, pad)
                if a is not None:
                    out.append(a)
            group = [v.label]
            last = v
            closing = 0.0  # gaps the blade closes before the last body moves
            cut, cut_closing = None, 0.0  # where the chain comes apart (apart="leave")
            while True:
                gap, who = _nearest_ahead(pts, owner, last, direction, set(group), clearance,
                                          back)
                wall = (hw - last.x_max) if direction == "right" else (last.x_min + hw)
                if gap < wall and who > 0 and gap < touch and len(group) < max_group:
                    if (hold is not None and cut is None
                            and chain_offset(last, by_label[who]) > hold):
                        if apart == "drop":
                            room = -math.inf  # the chain would come apart: not planned
                            break
                        cut, cut_closing = len(group), closing  # carried up to here only
                    group.append(who)
                    closing += max(gap, 0.0)
                    last = by_label[who]
                    continue
                margin = wall_margin
                if edge_margin > 0 and not seen_edge(obs, last, direction):
                    margin = wall_margin + edge_margin
                room = min(gap - clearance, wall - margin - wall_clear)
                if who > 0 and gap < wall and gap < touch:
                    room = -math.inf  # a longer row than max_group: not planned
                break
            # the bodies of a group must all be able to move: the room is the last one's
            longest = min(room, max_distance)
            if plate:
                longest = min(longest, _plate_room(pts, owner, set(group), direction, xs,
                                                   y_tip, t2, clearance) - clearance - closing)
            if longest < min_distance:
                continue
            seen = set()
            for f in fractions:
                d = longest * f
                key = round(d, 3)
                if d < min_distance or key in seen:
                    continue
                seen.add(key)
                # planned as if every body of the group moved by d (the first one moves the
                # closed gaps further: a centimetre or two, within the prediction's slack)
                travel = float(d + clearance + closing + pad)
                if cut is None:
                    out.append(Action(v.label, direction, travel, (float(xs), float(y_tip)),
                                      clearance + closing + pad, tuple(group[1:])))
                else:  # the same blade travel, the bodies from the cut on left where they are
                    out.append(Action(v.label, direction, travel, (float(xs), float(y_tip)),
                                      clearance + cut_closing + pad,
                                      tuple(group[1:cut])))
    if carry:
        out = [c for a in out
               if (c := _carry(a, views, pts, owner, hw, t2, clearance, wall_margin, wall_clear,
                               min_distance)) is not None]
    return out


def _carry(a: Action, views: list[BodyView], pts: np.ndarray, owner: np.ndarray, hw: float,
           t2: float, clearance: float, wall_margin: float, wall_clear: float,
           min_distance: float) -> Action | None:
    """``a`` with the seen bodies its blade's plate sweeps along added to its group (and
    shortened where one of them would meet a wall's margin or another body), or None when
    what is left moves the pushed body less than ``min_distance``."""
    xs, y_tip = a.start
    members = {a.label, *a.group}
    right = a.direction == "right"
    met = []
    for c in views:
        if c.label in members or c.y_front >= y_tip - 1e-3:
            continue
        gap = c.x_min - (xs + t2) if right else (xs - t2) - c.x_max
        if -1e-3 <= gap < a.distance:
            met.append((gap, c))
    if not met:
        return a
    met.sort(key=lambda gc: gc[0])
    travel, carried = a.distance, []
    for gap, c in met:
        if gap >= travel - 1e-4:
            break
        ahead, _ = _nearest_ahead(pts, owner, c, a.direction, members | {c.label}, clearance)
        wall = (hw - c.x_max) if right else (c.x_min + hw)
        room = max(min(ahead - clearance, wall - wall_margin - wall_clear), 0.0)
        travel = min(travel, max(gap, 0.0) + room)
        carried.append((gap, c))
    carried = [(g, c) for g, c in carried if g < travel - 1e-4]
    cut = a.distance - travel
    moves = [max(abs(d) - cut, 0.0) for _, d in a.planned_moves]
    if moves[0] < min_distance:
        return None
    if not carried:
        return Action(a.label, a.direction, travel, a.start, a.approach, a.group,
                      tuple(moves) if a.shifts else ())
    return Action(a.label, a.direction, travel, a.start, a.approach,
                  (*a.group, *(c.label for _, c in carried)),
                  (*moves, *(travel - max(g, 0.0) for g, _ in carried)), len(carried))


def _plate_room(pts: np.ndarray, owner: np.ndarray, group: set[int], direction: str,
                xs: float, y_tip: float, t2: float, clearance: float) -> float:
    """How far the blade's plate (from the front to ``y_tip``, centred at ``xs``) travels
    before it meets a seen point of anything but ``group``, less ``clearance``."""
    other = ~np.isin(owner, list(group)) & (pts[:, 1] < y_tip)
    if direction == "right":
        ahead = other & (pts[:, 0] > xs - t2)
        return float(pts[ahead, 0].min() - (xs + t2) - clearance) if ahead.any() else math.inf
    ahead = other & (pts[:, 0] < xs + t2)
    return float((xs - t2) - pts[ahead, 0].max() - clearance) if ahead.any() else math.inf


def _sweep(v: BodyView, direction: str, xs: float, y_tip: float, pts: np.ndarray,
           owner: np.ndarray, by_label: dict[int, BodyView], hw: float, clearance: float,
           min_distance: float, margin: float, pad: float = 0.0) -> Action | None:
    """The push of ``v`` that packs the row ahead of it against the wall (or the target);
    ``pad``: the blade's ``blade_pad`` (it starts that much further out and travels as much
    further)."""
    chain = [v]
    gaps: list[float] = []
    last = v
    while True:
        gap, who = _nearest_ahead(pts, owner, last, direction, {b.label for b in chain},
                                  clearance)
        wall = (hw - last.x_max) if direction == "right" else (last.x_min + hw)
        if who > 0 and gap < wall:
            gaps.append(max(gap - clearance, 0.0))
            last = by_label[who]
            chain.append(last)
            continue
        # stop short of the wall by a blade's width, so the row can be pushed back later
        final = max(gap - clearance, 0.0) if gap < wall else max(wall - clearance - margin, 0.0)
        break
    if len(chain) < 2:
        return None  # a single body: the ordinary push already goes as far as it can
    # body k moves by the gaps between it and the wall (or the target), all closed
    moves = [sum(gaps[k:]) + final for k in range(len(chain))]
    if moves[0] < min_distance:
        return None
    return Action(v.label, direction, float(moves[0] + clearance + pad),
                  (float(xs), float(y_tip)), clearance + pad, tuple(b.label for b in chain[1:]),
                  tuple(float(m) for m in moves))
