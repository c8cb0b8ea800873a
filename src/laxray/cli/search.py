"""``laxray search`` and ``laxray show``: a mechanical search on one scene file, printed or
pictured (the paper's Fig. 6)."""

from __future__ import annotations

import argparse
import json
from pathlib import Path

from .common import (
    CLIError,
    add_noise_options,
    add_perception_options,
    add_world_options,
    check_output_file,
    finite_arg,
    json_default,
    load_scene_file,
    make_cli_perception,
    make_cli_world,
    output_folder,
    percent,
    policy_arg,
    positive_int_arg,
    steps_arg,
    threshold_arg,
    world_options,
    write_bytes,
)


def _world(args: argparse.Namespace):
    """The world of ``--world`` (built now: a missing MuJoCo fails before any work)."""
    name, options = world_options(args)
    return "foss" if name == "foss" else make_cli_world(name, options)


def _world_words(world: dict | None) -> str:
    """``world foss`` or ``world mujoco (friction 0.3, ...)`` for a printed header."""
    if not world:
        return "world foss"
    params = ", ".join(f"{k} {v:g}" if isinstance(v, float) else f"{k} {v}"
                       for k, v in world.items() if k != "name" and v is not None)
    return f"world {world.get('name', '?')}" + (f" ({params})" if params else "")


def _cmd_search(args: argparse.Namespace) -> int:
    scene = load_scene_file(args.scene)
    from ..search import search

    # a real sensor's frame has pixels without a reading
    perception = make_cli_perception(args, args.fusion, allow_missing=args.noise)
    world = _world(args)
    noise = None
    if args.noise:
        from ..robot.sensor import PRIMESENSE

        noise = PRIMESENSE
    episode = search(scene, args.policy, perception, max_steps=args.max_steps,
                     success=args.success, fusion=args.fusion, noise=noise, world=world,
                     noise_seed=args.noise_seed)
    if args.json:
        print(json.dumps(episode.to_dict(), default=json_default))
        return 0
    print(f"search {args.scene}: policy {episode.policy}, {episode.perception} perception, "
          f"{args.fusion} fusion, {_world_words(episode.meta.get('world'))}, budget "
          f"{args.max_steps} pushes, found at {percent(args.success)} visible")
    print(f"  start: {percent(episode.initial_visible)} of the target visible, "
          f"entropy {episode.initial_entropy:.3f}")
    for k, r in enumerate(episode.records, 1):
        a = r.action
        planned = float(a["distance"])
        dist = f"{r.distance:.3f} m"
        if abs(r.distance - planned) > 5e-4:
            dist += f" of {planned:.3f} planned"
        moved = ", ".join(str(i) for i in r.moved) or "nothing"
        print(f"  step {k}: body {a['label']} {a['direction']} {dist}; moved {moved} "
              f"({r.stopped_by}); {percent(r.visible_fraction)} visible, entropy {r.entropy:.3f}, "
              f"decided in {r.decision_time:.3f} s")
    n = episode.steps
    pushes = f"{n} push" + ("" if n == 1 else "es")
    if episode.success:
        how = (f"the target was revealed after {pushes}" if n
               else "the target was already visible")
        print(f"success: yes, {how}")
    elif episode.end == "no-action":
        print(f"success: no, no feasible push was left after {pushes}")
    else:
        last = episode.records[-1].visible_fraction if episode.records else \
            episode.initial_visible
        print(f"success: no, the budget of {pushes} was spent with {percent(last)} of the "
              "target visible")
    return 0


def _cmd_show(args: argparse.Namespace) -> int:
    if args.output is None and args.frames is None:
        raise CLIError("nothing to write: give -o EPISODE.gif, --frames DIR or both")
    gif = None
    if args.output is not None:
        gif = check_output_file(args.output)
        if gif.suffix.lower() != ".gif":
            raise CLIError(f"-o {gif}: the animation is written as a GIF; give a file name "
                           "ending in .gif (and --frames DIR for PNG files)")
    folder = Path(args.frames) if args.frames is not None else None
    if folder is not None and folder.exists() and not folder.is_dir():
        raise CLIError(f"--frames {folder} exists and is not a folder")
    scene = load_scene_file(args.scene)
    # a real sensor's frame has pixels without a reading
    perception = make_cli_perception(args, allow_missing=args.noise)
    if folder is None:
        _show(args, scene, perception, gif, None)
        return 0
    with output_folder(folder, "--frames"):
        _show(args, scene, perception, gif, folder)
    return 0


def _show(args: argparse.Namespace, scene, perception, gif: Path | None,
          folder: Path | None) -> None:
    import matplotlib

    matplotlib.use("Agg")  # this process is ours: no window, whatever the environment says
    from ..envs.agents import Agent, run_episode
    from ..envs.shelf import ShelfSearchContinuousEnv
    from ..viz.episode import gif_bytes, png_bytes

    env = ShelfSearchContinuousEnv(render_mode="rgb_array", scene=scene,
                                   max_pushes=args.max_steps, success=args.success,
                                   perception=perception, sensor_noise=args.noise,
                                   world=_world(args))
    options = {"noise_seed": args.noise_seed} if args.noise else None
    run = run_episode(env, Agent(args.policy, "continuous", perception), options=options,
                      frames=True)
    noise = ", PrimeSense-like noise" if args.noise else ""
    print(f"show {args.scene}: policy {args.policy}, {args.perception} perception{noise}, "
          f"budget {args.max_steps} pushes, found at {percent(args.success)} visible")
    print(f"  start: {percent(run.infos[0]['visible_fraction'])} of the target visible")
    for k, info in enumerate(run.infos[1:], 1):
        p = info["push"]
        moved = ", ".join(str(i) for i in p["moved"]) or "nothing"
        who = f"body {p['body']}" if p["body"] is not None else "the blade"
        print(f"  step {k}: {who} {p['direction']} {p['distance']:.3f} m; moved {moved} "
              f"({p['stopped_by']}); {percent(info['visible_fraction'])} visible")
    n = run.steps
    pushes = f"{n} push" + ("" if n == 1 else "es")
    outcome = {"revealed": f"yes, after {pushes}" if n else "yes, the target was already visible",
               "budget": f"no, the budget of {pushes} was spent",
               "no-action": f"no, no feasible push was left after {pushes}"}[run.end]
    print(f"success: {outcome}")
    h, w = run.frames[0].shape[:2]
    frames = f"{len(run.frames)} frame" + ("" if len(run.frames) == 1 else "s")
    if gif is not None:
        write_bytes(gif, gif_bytes(run.frames, args.fps))
        print(f"wrote {gif}: {frames} of {w} x {h} pixels")
    if folder is not None:
        digits = max(2, len(str(len(run.frames) - 1)))
        for k, frame in enumerate(run.frames):
            write_bytes(folder / f"step-{k:0{digits}d}.png", png_bytes(frame))
        # frames of an earlier, longer episode would read as this one's
        for old in folder.glob("step-*.png"):
            tail = old.stem[len("step-"):]
            if tail.isdigit() and int(tail) >= len(run.frames):
                try:
                    old.unlink()
                except OSError:
                    pass
        print(f"wrote {frames} to {folder}/ (step-{0:0{digits}d}.png to "
              f"step-{len(run.frames) - 1:0{digits}d}.png)")


def _fps(text: str) -> float:
    v = finite_arg(text)
    if not 0.05 <= v <= 50:
        raise argparse.ArgumentTypeError(f"must be between 0.05 and 50 frames per second, "
                                         f"got {v:g}")
    return v


def add_parsers(sub: argparse._SubParsersAction) -> None:
    """Add ``search`` and ``show`` to the ``laxray`` subcommands."""
    p = sub.add_parser(
        "search", help="push occluders until the target is revealed",
        description="Mechanical search (paper Section IV): observe, compute the target "
                    "occupancy, let the policy choose a push, push in FOSS, and repeat until "
                    "the target is visible enough or the push budget is spent. Prints what "
                    "each push did, or with --json the episode record (success, steps, "
                    "actions, records, end, ...). The scene file is not changed.")
    p.add_argument("scene", metavar="SCENE.json", help="scene file to search")
    p.add_argument("--policy", type=policy_arg, default="default", metavar="NAME",
                   help="default (the best policy here: endgame, docs/endgame.md), reveal or "
                        "reveal-N (its lookahead N >= 1), foresight (docs/foresight.md), "
                        "posterior (endgame with learned pose weights, docs/posterior.md), "
                        "endgame-sweep (endgame with rows pushed all the way, "
                        "docs/endgame.md), or the "
                        "paper's uniform, dar, der-N for any N >= 1 "
                        "(der-1, der-2, der-3, ...; the lookahead's cost grows quickly with N)")
    add_perception_options(p)
    p.add_argument("--fusion", choices=("min", "poses"), default="min",
                   help="history fusion: the paper's pixel-wise min (default) or the exact "
                        "pose-set intersection")
    p.add_argument("--max-steps", type=steps_arg, default=10, metavar="N",
                   help="push budget (default %(default)s)")
    p.add_argument("--success", type=threshold_arg, default=0.9, metavar="F",
                   help="visible fraction of the target that counts as found, in (0, 1] "
                        "(default %(default)s)")
    p.add_argument("--json", action="store_true", help="print the episode record as JSON")
    add_noise_options(p)
    add_world_options(p)
    p.set_defaults(func=_cmd_search)

    p = sub.add_parser(
        "show", help="picture every step of a search: an animated GIF and PNG frames",
        description="Run a search on the scene (as laxray search does, in the Gymnasium "
                    "environment laxray/ShelfSearchContinuous-v0) and draw every step as the "
                    "paper's Fig. 6: the RGB view with the blade and a green arrow for the "
                    "push, the depth view with the target's 1D distributions along its "
                    "bottom (previous step blue, current view yellow, their minimum white), "
                    "and the shelf from above with the true poses and the pushed body "
                    "marked. Writes an animated GIF (-o), one PNG per step (--frames), or "
                    "both; the first frame is the start, each further one the scene after a "
                    "push. The scene file is not changed.")
    p.add_argument("scene", metavar="SCENE.json", help="scene file to search")
    p.add_argument("--policy", type=policy_arg, default="default", metavar="NAME",
                   help="default (endgame), reveal, reveal-N, foresight, posterior, "
                        "endgame-sweep, or the "
                        "paper's "
                        "uniform, dar, der-N (as in laxray search)")
    add_perception_options(p)
    add_noise_options(p)
    add_world_options(p)
    p.add_argument("--max-steps", type=positive_int_arg, default=10, metavar="N",
                   help="push budget, at least 1 (default %(default)s)")
    p.add_argument("--success", type=threshold_arg, default=0.9, metavar="F",
                   help="visible fraction of the target that counts as found, in (0, 1] "
                        "(default %(default)s)")
    p.add_argument("-o", "--output", default=None, metavar="EPISODE.gif",
                   help="animated GIF to write")
    p.add_argument("--frames", default=None, metavar="DIR",
                   help="folder for one PNG per step (DIR/step-00.png, ...), created if "
                        "missing; older step-NN.png files beyond this episode's are removed")
    p.add_argument("--fps", type=_fps, default=1.0, metavar="F",
                   help="frames per second of the GIF (default %(default)s)")
    p.set_defaults(func=_cmd_show)
