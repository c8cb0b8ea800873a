"""The ``laxray`` command: generate, render and push shelf scenes, and draw a demo figure.

Every command checks its arguments and its output folder before doing any work, writes each
output through a temporary file in the same folder and a rename (a failure leaves the old file
or none, never half a file), and reports a bad argument or a bad input as one line
``laxray: error: <message>`` on stderr with exit status 2, never as a traceback.

Run ``laxray --help`` or ``laxray COMMAND --help`` for the options.
"""

from __future__ import annotations

import argparse
import io
import json
import math
import os
import sys
import tempfile
from collections.abc import Sequence
from pathlib import Path

#: Exit status of a bad argument or a bad input.
EXIT_USAGE = 2
MAX_OCCLUDERS = 30


class CLIError(Exception):
    """A problem with the command line or its inputs; the message is shown to the user."""


class _UsageError(CLIError):
    def __init__(self, usage: str, message: str) -> None:
        super().__init__(message)
        self.usage = usage


class _Parser(argparse.ArgumentParser):
    """An ArgumentParser that raises instead of exiting, so :func:`main` returns a status."""

    def error(self, message: str):  # type: ignore[override]
        raise _UsageError(self.format_usage(), message)


# ---------------------------------------------------------------------------------------------
# argument types


def _occluders(text: str) -> int:
    try:
        n = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"must be an integer, got {text!r}") from None
    if not 0 <= n <= MAX_OCCLUDERS:
        raise argparse.ArgumentTypeError(f"must be between 0 and {MAX_OCCLUDERS}, got {n}")
    return n


def _seed(text: str) -> int:
    try:
        n = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"must be an integer, got {text!r}") from None
    if n < 0:
        raise argparse.ArgumentTypeError(f"must be a non-negative integer, got {n}")
    return n


def _body_id(text: str) -> int:
    try:
        n = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"must be an integer body id, got {text!r}") from None
    if n < 1:
        raise argparse.ArgumentTypeError(f"body ids are integers >= 1, got {n}")
    return n


def _finite(text: str) -> float:
    try:
        v = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"must be a number, got {text!r}") from None
    if not math.isfinite(v):
        raise argparse.ArgumentTypeError(f"must be a finite number, got {text!r}")
    return v


def _fraction(text: str) -> float:
    v = _finite(text)
    if not 0.0 <= v <= 1.0:
        raise argparse.ArgumentTypeError(f"must be between 0 and 1, got {v:g}")
    return v


def _positive(text: str) -> float:
    v = _finite(text)
    if v <= 0:
        raise argparse.ArgumentTypeError(f"must be positive (metres), got {v:g}")
    return v


def _distance(text: str) -> float:
    v = _finite(text)
    if v < 0:
        raise argparse.ArgumentTypeError(f"must be a non-negative distance in metres, got {v:g}")
    return v


# ---------------------------------------------------------------------------------------------
# output files


def _check_output_file(path: str | os.PathLike) -> Path:
    """Fail early, before any long work, when ``path`` cannot be written."""
    p = Path(path)
    if p.is_dir():
        raise CLIError(f"output {p} is a folder; give a file name")
    _check_output_folder(p.parent if str(p.parent) else Path("."), what=f"output {p}")
    return p


def _check_output_folder(folder: Path, what: str | None = None) -> None:
    prefix = f"{what}: " if what else ""
    if not folder.exists():
        raise CLIError(f"{prefix}folder {folder} does not exist")
    if not folder.is_dir():
        raise CLIError(f"{prefix}{folder} is not a folder")
    # os.access is no use here (it says yes to root); try the real thing
    try:
        fd, probe = tempfile.mkstemp(dir=folder, prefix=".laxray-probe.", suffix=".tmp")
    except OSError as exc:
        raise CLIError(f"{prefix}cannot write to folder {folder}: "
                       f"{exc.strerror or exc}") from None
    os.close(fd)
    os.unlink(probe)


def _write_bytes(path: Path, data: bytes) -> None:
    from .scene import write_atomic

    try:
        write_atomic(path, data)
    except OSError as exc:
        raise CLIError(f"cannot write {path}: {exc.strerror or exc}") from None


def _save_scene(scene, path: Path) -> None:
    from .scene import save_scene

    try:
        save_scene(scene, path)
    except OSError as exc:
        raise CLIError(f"cannot write {path}: {exc.strerror or exc}") from None


def _load_scene(path: str):
    from .scene import load_scene

    return load_scene(path)  # SceneError carries a full message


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


def _generate(occluders: int, seed: int, max_visible: float, jitter: bool,
              target_size: Sequence[float] | None):
    from .sim import GenerationError, generate_scene

    if occluders == 0 and max_visible < 1:
        raise CLIError("with no occluders nothing can hide the target: use --max-visible 1 "
                       "(or some occluders)")
    kwargs = {}
    if target_size is not None:
        kwargs["target_size"] = tuple(target_size)
    try:
        return generate_scene(occluders, seed, max_visible=max_visible, camera_jitter=jitter,
                              **kwargs)
    except GenerationError as exc:
        raise CLIError(str(exc)) from None


def _cmd_scene(args: argparse.Namespace) -> int:
    out = _check_output_file(args.output)
    scene = _generate(args.occluders, args.seed, args.max_visible, args.jitter, args.target_size)
    _save_scene(scene, out)
    from .render import visible_fraction

    print(f"wrote {out}: {len(scene.occluders)} occluders, target id {scene.target_id}, "
          f"{visible_fraction(scene):.0%} of the target visible")
    return 0


def _cmd_render(args: argparse.Namespace) -> int:
    out = _check_output_file(args.output)
    scene = _load_scene(args.scene)
    from .render import render

    obs = render(scene)
    _write_bytes(out, _observation_npz(obs))
    h, w = obs.shape
    amodal = int(obs.amodal_mask.sum()) if obs.amodal_mask is not None else 0
    vis = int(obs.target_mask.sum()) / amodal if amodal else 0.0
    print(f"wrote {out}: {w} x {h} depth, segmentation, rgb, target_mask, K, camera_to_world; "
          f"{vis:.0%} of the target visible")
    return 0


def _cmd_push(args: argparse.Namespace) -> int:
    out = _check_output_file(args.output)
    scene = _load_scene(args.scene)
    if not scene.has_body(args.body):
        ids = ", ".join(str(b.id) for b in scene.bodies)
        raise CLIError(f"{args.scene} has no body with id {args.body} (its ids: {ids})")
    if args.body == scene.target_id:
        raise CLIError(f"body {args.body} is the target, which is never pushed")
    from .render import visible_fraction
    from .sim import push

    start = tuple(args.start) if args.start is not None else None
    new, result = push(scene, args.body, args.direction, args.distance, start=start)
    _save_scene(new, out)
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


def _cmd_demo(args: argparse.Namespace) -> int:
    folder = Path(args.out)
    if folder.exists() and not folder.is_dir():
        raise CLIError(f"--out {folder} exists and is not a folder")
    created = not folder.exists()
    if created:
        try:
            folder.mkdir(parents=True)
        except OSError as exc:
            raise CLIError(f"cannot create folder {folder}: {exc.strerror or exc}") from None
    try:
        _check_output_folder(folder, what="--out")
        png, scene_path = _demo(args, folder)
    except BaseException:
        if created:
            try:
                folder.rmdir()  # only succeeds when nothing was written
            except OSError:
                pass
        raise
    print(f"wrote {png}")
    print(f"wrote {scene_path}")
    return 0


def _demo(args: argparse.Namespace, folder: Path) -> tuple[Path, Path]:
    import matplotlib

    matplotlib.use("Agg")  # this process is ours: no window, whatever the environment says
    from .render import render
    from .viz import demo_figure

    # an empty shelf cannot hide the target: show it in full view then
    scene = _generate(args.occluders, args.seed, 0.0 if args.occluders else 1.0, False, None)
    obs = render(scene)
    png = folder / "demo.png"
    scene_path = folder / "scene.json"
    try:
        demo_figure(scene, obs, png)
    except OSError as exc:
        raise CLIError(f"cannot write {png}: {exc.strerror or exc}") from None
    _save_scene(scene, scene_path)
    return png, scene_path


# ---------------------------------------------------------------------------------------------
# parser


def build_parser() -> argparse.ArgumentParser:
    """The argument parser of the ``laxray`` command (its errors raise, never exit)."""
    from . import __version__

    parser = _Parser(
        prog="laxray",
        description="LAX-RAY mechanical search on shelves, and FOSS, the First-Order Shelf "
                    "Simulator: generate random shelf scenes, render what the camera sees, "
                    "and push bodies sideways.",
        epilog="Run 'laxray COMMAND --help' for a command's options. Lengths are metres, in "
               "the shelf frame (x right across the shelf, y into it, z up); see docs/.",
    )
    parser.add_argument("--version", action="version", version=f"laxray {__version__}")
    sub = parser.add_subparsers(dest="command", metavar="COMMAND", required=True)

    p = sub.add_parser(
        "scene", help="generate a random shelf scene file",
        description="Draw a random shelf scene with a hidden target (the paper's FOSS body "
                    "distributions, Section V) and write it as a scene file "
                    "(docs/scene-format.md). The same seed gives the same scene.")
    p.add_argument("--occluders", type=_occluders, required=True, metavar="N",
                   help=f"number of bodies besides the target (0 to {MAX_OCCLUDERS})")
    p.add_argument("--seed", type=_seed, required=True, metavar="S",
                   help="random seed (non-negative integer)")
    p.add_argument("--jitter", action="store_true",
                   help="draw a random camera pose around the default one")
    p.add_argument("--max-visible", type=_fraction, default=0.0, metavar="F",
                   help="largest visible fraction of the target accepted (default 0: fully hidden)")
    p.add_argument("--target-size", type=_positive, nargs=3, metavar=("SX", "SY", "H"),
                   default=None,
                   help="target box footprint sides and height in metres (default: the "
                        "paper's 0.07 m cube)")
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
    p.add_argument("-o", "--output", required=True, metavar="OBS.npz", help="file to write")
    p.set_defaults(func=_cmd_render)

    p = sub.add_parser(
        "push", help="push one body sideways and write the new scene",
        description="First-order, frictionless push (paper Section V): the blade enters from "
                    "the open front to the side of the body and moves it left (-x) or right "
                    "(+x); whatever it meets moves along; the push stops at a wall or at the "
                    "target, which never moves. Prints what happened and writes the scene "
                    "after the push (unchanged if the blade could not be placed).")
    p.add_argument("scene", metavar="SCENE.json", help="scene file to read")
    p.add_argument("--body", type=_body_id, required=True, metavar="ID",
                   help="id of the body to push (not the target)")
    p.add_argument("--direction", choices=("left", "right"), required=True,
                   help="push direction: left is -x, right is +x")
    p.add_argument("--distance", type=_distance, required=True, metavar="D",
                   help="how far the blade should travel, metres (>= 0)")
    p.add_argument("--start", type=_finite, nargs=2, metavar=("X", "Y"), default=None,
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
    p.add_argument("--occluders", type=_occluders, default=6, metavar="N",
                   help=f"number of bodies besides the target (0 to {MAX_OCCLUDERS}; "
                        "default %(default)s)")
    p.add_argument("--seed", type=_seed, default=0, metavar="S",
                   help="random seed (default %(default)s)")
    p.add_argument("--out", default="laxray-out", metavar="DIR",
                   help="output folder, created if missing (default %(default)s)")
    p.set_defaults(func=_cmd_demo)
    return parser


def main(argv: list[str] | None = None) -> int:
    """Run the ``laxray`` command.

    Parameters
    ----------
    argv : list of str, optional
        Arguments after the program name; ``sys.argv[1:]`` by default.

    Returns
    -------
    int
        0 on success, 2 on a bad argument or a bad input (the message is on stderr).
    """
    from .scene import SceneError

    parser = build_parser()
    argv = sys.argv[1:] if argv is None else list(argv)
    if not argv:
        sys.stderr.write(parser.format_usage())
        print("laxray: error: no command given; choose one of scene, render, push, demo "
              "(laxray --help tells more)", file=sys.stderr)
        return EXIT_USAGE
    try:
        args = parser.parse_args(argv)
    except _UsageError as exc:
        sys.stderr.write(exc.usage)
        print(f"laxray: error: {exc}", file=sys.stderr)
        return EXIT_USAGE
    except SystemExit as exc:  # --help and --version
        return exc.code if isinstance(exc.code, int) else 0
    try:
        return args.func(args)
    except (CLIError, SceneError) as exc:
        print(f"laxray: error: {exc}", file=sys.stderr)
    except ValueError as exc:  # e.g. a push the physics refuses to consider
        print(f"laxray: error: {exc}", file=sys.stderr)
    except KeyboardInterrupt:
        print("laxray: interrupted", file=sys.stderr)
        return 130
    return EXIT_USAGE


if __name__ == "__main__":  # pragma: no cover
    raise SystemExit(main())
