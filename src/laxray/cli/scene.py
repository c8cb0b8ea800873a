"""``laxray scene``, ``render``, ``push``, ``demo`` and ``occupancy``: one scene file at a time."""

from __future__ import annotations

import argparse
import io
import json
from collections.abc import Sequence
from pathlib import Path

from .common import (
    MAX_GRID_POSES,
    MAX_OCCLUDERS,
    CLIError,
    add_noise_options,
    add_perception_options,
    body_id_arg,
    check_output_file,
    check_weights_option,
    distance_arg,
    finite_arg,
    fraction_arg,
    grid_spec,
    load_scene_file,
    make_cli_perception,
    occluders_arg,
    old_content,
    output_folder,
    positive_arg,
    positive_int_arg,
    restore,
    save_scene_file,
    seed_arg,
    write_bytes,
)


def _aspect(text: str) -> str:
    from ..sim import target_size_from_aspect

    try:
        target_size_from_aspect(text)
    except ValueError as exc:
        raise argparse.ArgumentTypeError(str(exc)) from None
    return text


def _generate(occluders: int, seed: int, max_visible: float, jitter: bool,
              target_size: Sequence[float] | None, target_aspect: str | None = None,
              occluder_set: str = "paper"):
    from ..sim import OCCLUDER_SETS, GenerationError, generate_scene

    if occluders == 0 and max_visible < 1:
        raise CLIError("with no occluders nothing can hide the target: use --max-visible 1 "
                       "(or some occluders)")
    if target_size is not None and target_aspect is not None:
        raise CLIError("give either --target-size or --target-aspect")
    kwargs = {"occluders": OCCLUDER_SETS[occluder_set]}
    if target_size is not None:
        kwargs["target_size"] = tuple(target_size)
    if target_aspect is not None:
        kwargs["target_aspect"] = target_aspect
    try:
        return generate_scene(occluders, seed, max_visible=max_visible, camera_jitter=jitter,
                              **kwargs)
    except GenerationError as exc:
        raise CLIError(str(exc)) from None


def _cmd_scene(args: argparse.Namespace) -> int:
    out = check_output_file(args.output)
    scene = _generate(args.occluders, args.seed, args.max_visible, args.jitter, args.target_size,
                      args.target_aspect, args.occluder_set)
    save_scene_file(scene, out)
    from ..render import visible_fraction

    print(f"wrote {out}: {len(scene.occluders)} occluders, target id {scene.target_id}, "
          f"{visible_fraction(scene):.0%} of the target visible")
    return 0


def _rendered(args: argparse.Namespace):
    """The scene file's observation, with sensor noise under ``--noise``."""
    scene = load_scene_file(args.scene)
    from ..render import render

    obs = render(scene)
    if args.noise:
        import numpy as np

        from ..robot.sensor import PRIMESENSE

        obs = PRIMESENSE.apply_to_observation(obs, np.random.default_rng(args.noise_seed))
    return obs


def _cmd_render(args: argparse.Namespace) -> int:
    if args.format == "png":
        if args.out_dir is None or args.output is not None:
            raise CLIError("--format png writes into a folder: give --out-dir DIR, not -o")
        out = Path(args.out_dir)
        # a folder this creates is removed again when the scene or the writing fails
        with output_folder(out, "--out-dir"):
            obs = _rendered(args)
            from ..robot.frames_io import write_frame

            try:
                files = write_frame(out, obs.depth, obs.rgb, obs.camera, obs.shelf)
            except OSError as exc:
                raise CLIError(f"cannot write into {out}: {exc.strerror or exc}") from None
        h, w = obs.shape
        print(f"wrote {', '.join(str(f) for f in files)}: {w} x {h}"
              f"{', PrimeSense-like noise' if args.noise else ''}; target size "
              f"{' '.join(f'{v:g}' for v in obs.target_size)} m")
        return 0
    if args.output is None or args.out_dir is not None:
        raise CLIError("--format npz writes one file: give -o OBS.npz (--out-dir is for "
                       "--format png)")
    out = check_output_file(args.output)
    obs = _rendered(args)
    write_bytes(out, _observation_npz(obs))
    h, w = obs.shape
    amodal = int(obs.amodal_mask.sum()) if obs.amodal_mask is not None else 0
    vis = int(obs.target_mask.sum()) / amodal if amodal else 0.0
    print(f"wrote {out}: {w} x {h} depth, segmentation, rgb, target_mask, K, camera_to_world; "
          f"{vis:.0%} of the target visible")
    return 0


def _cmd_push(args: argparse.Namespace) -> int:
    out = check_output_file(args.output)
    scene = load_scene_file(args.scene)
    if not scene.has_body(args.body):
        ids = ", ".join(str(b.id) for b in scene.bodies)
        raise CLIError(f"{args.scene} has no body with id {args.body} (its ids: {ids})")
    if args.body == scene.target_id:
        raise CLIError(f"body {args.body} is the target, which is never pushed")
    from ..render import visible_fraction
    from ..sim import push

    start = tuple(args.start) if args.start is not None else None
    new, result = push(scene, args.body, args.direction, args.distance, start=start)
    save_scene_file(new, out)
    visible = visible_fraction(new)
    report = {
        "body": args.body,
        "direction": args.direction,
        "requested": result.requested,
        "distance": result.distance,
        "moved": list(result.moved),
        "stopped_by": result.stopped_by,
        "detail": result.detail,
        "start": list(result.start),
        "target_visible": visible,
        "output": str(out),
    }
    if args.json:
        print(json.dumps(report))
        return 0
    moved = ", ".join(str(i) for i in result.moved) or "none"
    print(f"push body {args.body} {args.direction} by {result.requested:.4f} m")
    print(f"  distance travelled: {result.distance:.4f} m")
    print(f"  moved bodies: {moved}")
    print(f"  stopped_by: {result.stopped_by}")
    print(f"  detail: {result.detail or '-'}")
    print(f"  blade start: ({result.start[0]:.4f}, {result.start[1]:.4f}) m")
    print(f"  target visible after the push: {visible:.0%}")
    print(f"wrote {out}")
    return 0


def _occupancy_npz(p, P, obs, entropy: float, grid) -> bytes:  # noqa: N803
    import numpy as np

    buf = io.BytesIO()
    np.savez_compressed(
        buf,
        p=np.asarray(p, dtype=float),
        P=np.asarray(P, dtype=float),
        depth=obs.depth,
        target_mask=obs.target_mask,
        entropy=np.array(entropy),
        perception=np.array("exact" if grid is not None else "learned"),
        **({} if grid is None else {"grid": np.array([grid.nx, grid.ny, grid.nrot])}),
    )
    return buf.getvalue()


def _cmd_occupancy(args: argparse.Namespace) -> int:
    grid = grid_spec(args.grid)
    out = check_output_file(args.output)
    png = out.with_suffix(".png")
    if png == out:
        raise CLIError(f"output {out} ends in .png, the name of the picture written beside it; "
                       "give the .npz file name")
    if png.is_dir():
        raise CLIError(f"{png}, the picture written beside {out}, is a folder")
    learned = args.perception == "learned"
    check_weights_option(args)
    if learned and args.grid is not None:
        raise CLIError("--grid is for --perception exact (the network has no pose grid)")
    scene = load_scene_file(args.scene)

    from ..perception.belief import ExactPerception, entropy
    from ..perception.occupancy import ExactOccupancy
    from ..render import render
    from ..viz import occupancy_figure

    perception = (make_cli_perception(args) if learned
                  else ExactPerception(occupancy=ExactOccupancy(grid=grid)))
    obs = render(scene).without_truth()
    belief = perception.update(obs)
    p = belief.p
    if not float(p.sum()) > 0:
        if learned:
            raise CLIError("the network puts no mass anywhere in the image: nothing to write")
        raise CLIError(f"no target pose on the {grid.nx} x {grid.ny} x {grid.nrot} grid covers "
                       "any pixel of the image: nothing to write")
    P = belief.P_normalised  # noqa: N806 - one observation: the normalised column sums of p
    c = entropy(P)
    kept = int(belief.alive.sum()) if belief.alive is not None else None

    old_npz = old_content(out)
    write_bytes(out, _occupancy_npz(p, P, obs, c, None if learned else grid))
    how = ("learned occupancy" if learned else
           f"target occupancy on a {grid.nx} x {grid.ny} x {grid.nrot} pose grid")
    title = f"{Path(args.scene).name}: {how}, entropy of P = {c:.3f} nats"
    try:
        occupancy_figure(obs, p, P, png, title=title)
    except OSError as exc:
        restore(out, old_npz)
        raise CLIError(f"cannot write {png}: {exc.strerror or exc}") from None
    except BaseException:
        restore(out, old_npz)
        raise
    h, w = p.shape
    poses = f", {kept} of {grid.size} poses consistent" if kept is not None else ""
    what = ("learned perception" if learned
            else f"grid {grid.nx} x {grid.ny} x {grid.nrot}{poses}")
    print(f"wrote {out}: p ({w} x {h}), P ({w} columns), depth, target_mask; {what}")
    print(f"wrote {png}")
    print(f"entropy of P: {c:.4f} nats")
    return 0


def _cmd_demo(args: argparse.Namespace) -> int:
    folder = Path(args.out)
    if folder.exists() and not folder.is_dir():
        raise CLIError(f"--out {folder} exists and is not a folder")
    with output_folder(folder, "--out"):
        png, scene_path = _demo(args, folder)
    print(f"wrote {png}")
    print(f"wrote {scene_path}")
    return 0


def _demo(args: argparse.Namespace, folder: Path) -> tuple[Path, Path]:
    import matplotlib

    matplotlib.use("Agg")  # this process is ours: no window, whatever the environment says
    from ..render import render
    from ..viz import demo_figure

    # an empty shelf cannot hide the target: show it in full view then
    scene = _generate(args.occluders, args.seed, 0.0 if args.occluders else 1.0, False, None)
    obs = render(scene)
    png = folder / "demo.png"
    scene_path = folder / "scene.json"
    try:
        demo_figure(scene, obs, png)
    except OSError as exc:
        raise CLIError(f"cannot write {png}: {exc.strerror or exc}") from None
    save_scene_file(scene, scene_path)
    return png, scene_path



def add_parsers(sub: argparse._SubParsersAction) -> None:
    """Add ``scene``, ``render``, ``push``, ``demo`` and ``occupancy`` to the ``laxray``
    subcommands."""
    p = sub.add_parser(
        "scene", help="generate a random shelf scene file",
        description="Draw a random shelf scene with a hidden target (the paper's FOSS body "
                    "distributions, Section V) and write it as a scene file "
                    "(docs/scene-format.md). The same seed gives the same scene.")
    p.add_argument("--occluders", type=occluders_arg, required=True, metavar="N",
                   help=f"number of bodies besides the target (0 to {MAX_OCCLUDERS})")
    p.add_argument("--seed", type=seed_arg, required=True, metavar="S",
                   help="random seed (non-negative integer)")
    p.add_argument("--jitter", action="store_true",
                   help="draw a random camera pose around the default one")
    p.add_argument("--max-visible", type=fraction_arg, default=0.0, metavar="F",
                   help="largest visible fraction of the target accepted (default 0: fully hidden)")
    p.add_argument("--target-size", type=positive_arg, nargs=3, metavar=("SX", "SY", "H"),
                   default=None,
                   help="target box footprint sides and height in metres (default: the "
                        "paper's 0.07 m cube)")
    p.add_argument("--target-aspect", type=_aspect, default=None, metavar="W:H",
                   help="target box of width:height W:H, 0.07 m deep, with the volume of the "
                        "paper's cube (the learned model's targets: 1:2, 1:1, 2:1, 3:1, 4:1)")
    p.add_argument("--occluder-set", choices=("paper", "held-out", "deep"), default="paper",
                   help="occluder distribution: the paper's (default), held-out (prisms, "
                        "taller and wider bodies: for testing learned perception) or deep "
                        "(the paper's with boxes up to 2.5 times as deep as wide: for "
                        "training)")
    p.add_argument("-o", "--output", required=True, metavar="SCENE.json",
                   help="scene file to write")
    p.set_defaults(func=_cmd_scene)

    p = sub.add_parser(
        "render", help="render a scene to depth, segmentation and RGB",
        description="Ray-cast the scene from its camera and write a NumPy .npz with the arrays "
                    "depth (float32 metres along the optical axis, H x W), segmentation (int32 "
                    "body ids, 0 for the shelf), rgb (uint8, H x W x 3), target_mask (bool, "
                    "the target's visible pixels), K (3 x 3 intrinsics), camera_to_world "
                    "(4 x 4 pose), shelf (width, depth, height) and target_size (sx, sy, h).")
    p.add_argument("scene", metavar="SCENE.json", help="scene file to render")
    p.add_argument("-o", "--output", default=None, metavar="OBS.npz",
                   help="file to write (with --format npz, the default)")
    p.add_argument("--format", choices=("npz", "png"), default="npz",
                   help="npz (default): the arrays above in one file; png: what a camera "
                        "driver writes, rgb.png, depth.png (16-bit millimetres, 0 = no "
                        "reading), camera.json and shelf.json in --out-dir (docs/plan.md)")
    p.add_argument("--out-dir", default=None, metavar="DIR", help="folder for --format png")
    add_noise_options(p)
    p.set_defaults(func=_cmd_render)

    p = sub.add_parser(
        "push", help="push one body sideways and write the new scene",
        description="First-order, frictionless push (paper Section V): the blade enters from "
                    "the open front to the side of the body and moves it left (-x) or right "
                    "(+x); whatever it meets moves along; the push stops at a wall or at the "
                    "target, which never moves. Prints what happened and writes the scene "
                    "after the push (unchanged if the blade could not be placed).")
    p.add_argument("scene", metavar="SCENE.json", help="scene file to read")
    p.add_argument("--body", type=body_id_arg, required=True, metavar="ID",
                   help="id of the body to push (not the target)")
    p.add_argument("--direction", choices=("left", "right"), required=True,
                   help="push direction: left is -x, right is +x")
    p.add_argument("--distance", type=distance_arg, required=True, metavar="D",
                   help="how far the blade should travel, metres (>= 0)")
    p.add_argument("--start", type=finite_arg, nargs=2, metavar=("X", "Y"), default=None,
                   help="blade tip start point in the shelf frame, metres (default: touching "
                        "the body on the side away from the push, at the depth of its centre)")
    p.add_argument("--json", action="store_true", help="print the result as one JSON object")
    p.add_argument("-o", "--output", required=True, metavar="OUT.json",
                   help="scene file to write (may be the input file)")
    p.set_defaults(func=_cmd_push)

    p = sub.add_parser(
        "demo", help="generate, render and draw one scene",
        description="Generate a scene with a hidden target, render it, and write DIR/demo.png "
                    "(RGB, depth, segmentation and a top-down view of the shelf) and "
                    "DIR/scene.json.")
    p.add_argument("--occluders", type=occluders_arg, default=6, metavar="N",
                   help=f"number of bodies besides the target (0 to {MAX_OCCLUDERS}; "
                        "default %(default)s)")
    p.add_argument("--seed", type=seed_arg, default=0, metavar="S",
                   help="random seed (default %(default)s)")
    p.add_argument("--out", default="laxray-out", metavar="DIR",
                   help="output folder, created if missing (default %(default)s)")
    p.set_defaults(func=_cmd_demo)

    p = sub.add_parser(
        "occupancy", help="where the hidden target can be, from one view",
        description="Render the scene and compute the exact target occupancy of that view "
                    "(every target pose on a grid of floor positions and rotations that the "
                    "depth image and the target's visible pixels allow; paper Section IV-A). "
                    "Writes a NumPy .npz with p (2D occupancy over the image, sums to 1), P "
                    "(its normalised column sums, one per image column), depth and "
                    "target_mask, and a picture beside it (the same name ending in .png): the "
                    "depth image with P along its bottom edge, and p over the RGB image. "
                    "Prints the entropy of P.")
    p.add_argument("scene", metavar="SCENE.json", help="scene file to observe")
    add_perception_options(p)
    p.add_argument("--grid", type=positive_int_arg, nargs=3, metavar=("NX", "NY", "NROT"),
                   default=None,
                   help="target poses across the shelf, into it, and rotations (default: the "
                        f"paper's 14 16 8; at most {MAX_GRID_POSES} poses in all)")
    p.add_argument("-o", "--output", required=True, metavar="OCC.npz",
                   help="file to write; the picture goes beside it with the suffix .png")
    p.set_defaults(func=_cmd_occupancy)


def _observation_npz(obs) -> bytes:
    import numpy as np

    buf = io.BytesIO()
    np.savez_compressed(
        buf,
        depth=obs.depth,
        segmentation=obs.segmentation,
        rgb=obs.rgb,
        target_mask=obs.target_mask,
        K=obs.camera.K,
        camera_to_world=np.array(obs.camera.camera_to_world),
        shelf=np.array([obs.shelf.width, obs.shelf.depth, obs.shelf.height]),
        target_size=np.array(obs.target_size, dtype=float),
    )
    return buf.getvalue()


# ---------------------------------------------------------------------------------------------
# commands
