"""The ``laxray`` command: generate, render and push shelf scenes, draw a demo figure, compute
the target occupancy of a view and run a mechanical search.

Every command checks its arguments and its output folder before doing any work, writes each
output through a temporary file in the same folder and a rename (a failure leaves the old file
or none, never half a file), and reports a bad argument or a bad input as one line
``laxray: error: <message>`` on stderr with exit status 2, never as a traceback.

Run ``laxray --help`` or ``laxray COMMAND --help`` for the options.
"""

from __future__ import annotations

import argparse
import contextlib
import io
import json
import math
import os
import sys
import tempfile
from collections.abc import Iterator, Sequence
from pathlib import Path

#: Exit status of a bad argument or a bad input.
EXIT_USAGE = 2
MAX_OCCLUDERS = 30
#: Most target poses ``--grid`` may enumerate (each takes some 12 kB at 256 x 256 pixels).
MAX_GRID_POSES = 50_000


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


def _grid_count(text: str) -> int:
    try:
        n = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"must be a positive integer, got {text!r}") from None
    if n < 1:
        raise argparse.ArgumentTypeError(f"must be a positive integer, got {n}")
    return n


def _steps(text: str) -> int:
    try:
        n = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"must be an integer, got {text!r}") from None
    if n < 0:
        raise argparse.ArgumentTypeError(f"must be a non-negative number of pushes, got {n}")
    return n


def _threshold(text: str) -> float:
    v = _finite(text)
    if not 0.0 < v <= 1.0:
        raise argparse.ArgumentTypeError(f"must be a visible fraction in (0, 1], got {v:g}")
    return v


def _known_policies() -> str:
    """The registered policy names, patterns written readably (``der-N``)."""
    import re

    from .policy.base import available

    names, pattern = [], False
    for name in available():
        readable = re.sub(r"\(\\d\+\)", "N", name)
        pattern |= readable != name
        names.append(readable)
    return ", ".join(names) + (", where N is a positive integer" if pattern else "")


def _policy(text: str) -> str:
    from .policy.base import make_policy

    try:
        policy = make_policy(text)
    except ValueError as exc:
        if str(exc).startswith("unknown policy"):
            raise argparse.ArgumentTypeError(
                f"unknown policy {text!r} (known: {_known_policies()})") from None
        raise argparse.ArgumentTypeError(f"policy {text!r}: {exc}") from None
    return policy.name  # "default" is recorded as the policy it stands for


def _perception(text: str) -> str:
    from .search import PERCEPTIONS

    if text.lower() not in PERCEPTIONS:
        raise argparse.ArgumentTypeError(
            f"unknown perception {text!r} (known: {', '.join(PERCEPTIONS)})")
    return text.lower()


def add_noise_options(p: argparse.ArgumentParser) -> None:
    """``--noise`` and ``--noise-seed``: the PrimeSense-like sensor model (docs/sensor.md)."""
    p.add_argument("--noise", action="store_true",
                   help="PrimeSense-like sensor noise: depth noise and quantisation, missing "
                        "readings at shadows, edges and grazing surfaces, colour noise "
                        "(docs/sensor.md)")
    p.add_argument("--noise-seed", type=_seed, default=0, metavar="S",
                   help="seed of the sensor noise (default 0)")


def add_perception_options(p: argparse.ArgumentParser) -> None:
    """``--perception`` and ``--weights`` (shared by occupancy, search and benchmark)."""
    p.add_argument("--perception", type=_perception, default="exact", metavar="NAME",
                   help="occupancy model: exact (pose enumeration; the default) or learned "
                        "(the occupancy network; needs torch: pip install 'laxray[learn]')")
    p.add_argument("--weights", default=None, metavar="FILE",
                   help="network weights for --perception learned (default: the ones shipped "
                        "with laxray)")


def _check_weights_option(args: argparse.Namespace) -> None:
    if args.weights is not None and args.perception != "learned":
        raise CLIError("--weights is for --perception learned")


def perception_name(args: argparse.Namespace) -> str:
    """The perception ``--perception``/``--weights`` name as a string for workers and records:
    ``exact``, ``learned`` (the shipped network) or ``learned:<absolute weights path>``."""
    _check_weights_option(args)
    if args.weights is not None:
        return f"learned:{Path(args.weights).resolve()}"
    return args.perception


def make_cli_perception(args: argparse.Namespace, fusion: str = "min",
                        allow_missing: bool = False):
    """The perception ``--perception``/``--weights`` ask for, built now (before long work), with
    a missing torch or a bad weights file reported as a :class:`CLIError`; ``allow_missing``
    as :func:`laxray.search.make_perception` (for a noisy sensor's frames)."""
    from .learn import TorchMissing
    from .search import make_perception

    _check_weights_option(args)
    try:
        return make_perception(args.perception, fusion, args.weights, allow_missing)
    except (TorchMissing, ValueError) as exc:
        raise CLIError(str(exc)) from None


def _grid_spec(values: Sequence[int] | None):
    """The ``GridSpec`` of ``--grid NX NY NROT`` (the default enumeration when not given)."""
    from .perception.occupancy import DEFAULT_GRID, GridSpec

    if values is None:
        return DEFAULT_GRID
    nx, ny, nrot = values
    total = nx * ny * nrot
    if total > MAX_GRID_POSES:
        raise CLIError(f"--grid {nx} {ny} {nrot} enumerates {total} target poses; at most "
                       f"{MAX_GRID_POSES} are allowed")
    try:
        return GridSpec(nx, ny, nrot)
    except ValueError as exc:
        raise CLIError(f"--grid: {exc}") from None


def _json_default(obj):
    """``json.dumps`` fallback for NumPy scalars and arrays."""
    import numpy as np

    if isinstance(obj, np.ndarray):
        return obj.tolist()
    if isinstance(obj, np.generic):
        return obj.item()
    if isinstance(obj, tuple | set | frozenset):
        return list(obj)
    raise TypeError(f"{type(obj).__name__} is not JSON serialisable")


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


@contextlib.contextmanager
def _output_folder(folder: Path, what: str) -> Iterator[None]:
    """Create ``folder`` if missing and check it can be written; if the work inside the block
    fails, remove the folder again when this created it and nothing was written there."""
    # the folders this creates, deepest first: the folder and any missing parents
    created = [p for p in (folder, *folder.parents) if not p.exists()]
    if created:
        try:
            folder.mkdir(parents=True)
        except OSError as exc:
            raise CLIError(f"cannot create folder {folder}: {exc.strerror or exc}") from None
    try:
        _check_output_folder(folder, what=what)
        yield
    except BaseException:
        for p in created:
            try:
                p.rmdir()  # only succeeds when nothing was written
            except OSError:
                break
        raise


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


def _old_content(path: Path) -> bytes | None:
    """What ``path`` holds now (None when it is no file), to put back if a later write fails."""
    try:
        return path.read_bytes() if path.is_file() else None
    except OSError:
        return None


def _restore(path: Path, old: bytes | None) -> None:
    """Undo a write: put the old content back, or remove a file that was not there."""
    from .scene import write_atomic

    try:
        if old is None:
            path.unlink(missing_ok=True)
        else:
            write_atomic(path, old)
    except OSError:
        pass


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


def _aspect(text: str) -> str:
    from .sim import target_size_from_aspect

    try:
        target_size_from_aspect(text)
    except ValueError as exc:
        raise argparse.ArgumentTypeError(str(exc)) from None
    return text


def _generate(occluders: int, seed: int, max_visible: float, jitter: bool,
              target_size: Sequence[float] | None, target_aspect: str | None = None,
              occluder_set: str = "paper"):
    from .sim import OCCLUDER_SETS, GenerationError, generate_scene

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
    out = _check_output_file(args.output)
    scene = _generate(args.occluders, args.seed, args.max_visible, args.jitter, args.target_size,
                      args.target_aspect, args.occluder_set)
    _save_scene(scene, out)
    from .render import visible_fraction

    print(f"wrote {out}: {len(scene.occluders)} occluders, target id {scene.target_id}, "
          f"{visible_fraction(scene):.0%} of the target visible")
    return 0


def _rendered(args: argparse.Namespace):
    """The scene file's observation, with sensor noise under ``--noise``."""
    scene = _load_scene(args.scene)
    from .render import render

    obs = render(scene)
    if args.noise:
        import numpy as np

        from .sensor import PRIMESENSE

        obs = PRIMESENSE.apply_to_observation(obs, np.random.default_rng(args.noise_seed))
    return obs


def _cmd_render(args: argparse.Namespace) -> int:
    if args.format == "png":
        if args.out_dir is None or args.output is not None:
            raise CLIError("--format png writes into a folder: give --out-dir DIR, not -o")
        out = Path(args.out_dir)
        # a folder this creates is removed again when the scene or the writing fails
        with _output_folder(out, "--out-dir"):
            obs = _rendered(args)
            from .frames_io import write_frame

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
    out = _check_output_file(args.output)
    obs = _rendered(args)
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
    grid = _grid_spec(args.grid)
    out = _check_output_file(args.output)
    png = out.with_suffix(".png")
    if png == out:
        raise CLIError(f"output {out} ends in .png, the name of the picture written beside it; "
                       "give the .npz file name")
    if png.is_dir():
        raise CLIError(f"{png}, the picture written beside {out}, is a folder")
    learned = args.perception == "learned"
    _check_weights_option(args)
    if learned and args.grid is not None:
        raise CLIError("--grid is for --perception exact (the network has no pose grid)")
    scene = _load_scene(args.scene)

    from .perception.belief import ExactPerception, entropy
    from .perception.occupancy import ExactOccupancy
    from .render import render
    from .viz import occupancy_figure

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

    old_npz = _old_content(out)
    _write_bytes(out, _occupancy_npz(p, P, obs, c, None if learned else grid))
    how = ("learned occupancy" if learned else
           f"target occupancy on a {grid.nx} x {grid.ny} x {grid.nrot} pose grid")
    title = f"{Path(args.scene).name}: {how}, entropy of P = {c:.3f} nats"
    try:
        occupancy_figure(obs, p, P, png, title=title)
    except OSError as exc:
        _restore(out, old_npz)
        raise CLIError(f"cannot write {png}: {exc.strerror or exc}") from None
    except BaseException:
        _restore(out, old_npz)
        raise
    h, w = p.shape
    poses = f", {kept} of {grid.size} poses consistent" if kept is not None else ""
    what = ("learned perception" if learned
            else f"grid {grid.nx} x {grid.ny} x {grid.nrot}{poses}")
    print(f"wrote {out}: p ({w} x {h}), P ({w} columns), depth, target_mask; {what}")
    print(f"wrote {png}")
    print(f"entropy of P: {c:.4f} nats")
    return 0


def _percent(v: float) -> str:
    """A visible fraction as a percentage, rounded down (89.96 % never reads as 90 %)."""
    return f"{math.floor(v * 1000 + 1e-9) / 10:.1f}%"


def _cmd_search(args: argparse.Namespace) -> int:
    scene = _load_scene(args.scene)
    from .search import search

    # a real sensor's frame has pixels without a reading
    perception = make_cli_perception(args, args.fusion, allow_missing=args.noise)
    noise = None
    if args.noise:
        from .sensor import PRIMESENSE

        noise = PRIMESENSE
    episode = search(scene, args.policy, perception, max_steps=args.max_steps,
                     success=args.success, fusion=args.fusion, noise=noise,
                     noise_seed=args.noise_seed)
    if args.json:
        print(json.dumps(episode.to_dict(), default=_json_default))
        return 0
    print(f"search {args.scene}: policy {episode.policy}, {episode.perception} perception, "
          f"{args.fusion} fusion, budget {args.max_steps} pushes, found at "
          f"{_percent(args.success)} visible")
    print(f"  start: {_percent(episode.initial_visible)} of the target visible, "
          f"entropy {episode.initial_entropy:.3f}")
    for k, r in enumerate(episode.records, 1):
        a = r.action
        planned = float(a["distance"])
        dist = f"{r.distance:.3f} m"
        if abs(r.distance - planned) > 5e-4:
            dist += f" of {planned:.3f} planned"
        moved = ", ".join(str(i) for i in r.moved) or "nothing"
        print(f"  step {k}: body {a['label']} {a['direction']} {dist}; moved {moved} "
              f"({r.stopped_by}); {_percent(r.visible_fraction)} visible, entropy {r.entropy:.3f}, "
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
        print(f"success: no, the budget of {pushes} was spent with {_percent(last)} of the "
              "target visible")
    return 0


def _cmd_show(args: argparse.Namespace) -> int:
    if args.output is None and args.frames is None:
        raise CLIError("nothing to write: give -o EPISODE.gif, --frames DIR or both")
    gif = None
    if args.output is not None:
        gif = _check_output_file(args.output)
        if gif.suffix.lower() != ".gif":
            raise CLIError(f"-o {gif}: the animation is written as a GIF; give a file name "
                           "ending in .gif (and --frames DIR for PNG files)")
    folder = Path(args.frames) if args.frames is not None else None
    if folder is not None and folder.exists() and not folder.is_dir():
        raise CLIError(f"--frames {folder} exists and is not a folder")
    scene = _load_scene(args.scene)
    # a real sensor's frame has pixels without a reading
    perception = make_cli_perception(args, allow_missing=args.noise)
    if folder is None:
        _show(args, scene, perception, gif, None)
        return 0
    with _output_folder(folder, "--frames"):
        _show(args, scene, perception, gif, folder)
    return 0


def _show(args: argparse.Namespace, scene, perception, gif: Path | None,
          folder: Path | None) -> None:
    import matplotlib

    matplotlib.use("Agg")  # this process is ours: no window, whatever the environment says
    from .agents import Agent, run_episode
    from .env import ShelfSearchContinuousEnv
    from .episode_frames import gif_bytes, png_bytes

    env = ShelfSearchContinuousEnv(render_mode="rgb_array", scene=scene,
                                   max_pushes=args.max_steps, success=args.success,
                                   perception=perception, sensor_noise=args.noise)
    options = {"noise_seed": args.noise_seed} if args.noise else None
    run = run_episode(env, Agent(args.policy, "continuous", perception), options=options,
                      frames=True)
    noise = ", PrimeSense-like noise" if args.noise else ""
    print(f"show {args.scene}: policy {args.policy}, {args.perception} perception{noise}, "
          f"budget {args.max_steps} pushes, found at {_percent(args.success)} visible")
    print(f"  start: {_percent(run.infos[0]['visible_fraction'])} of the target visible")
    for k, info in enumerate(run.infos[1:], 1):
        p = info["push"]
        moved = ", ".join(str(i) for i in p["moved"]) or "nothing"
        who = f"body {p['body']}" if p["body"] is not None else "the blade"
        print(f"  step {k}: {who} {p['direction']} {p['distance']:.3f} m; moved {moved} "
              f"({p['stopped_by']}); {_percent(info['visible_fraction'])} visible")
    n = run.steps
    pushes = f"{n} push" + ("" if n == 1 else "es")
    outcome = {"revealed": f"yes, after {pushes}" if n else "yes, the target was already visible",
               "budget": f"no, the budget of {pushes} was spent",
               "no-action": f"no, no feasible push was left after {pushes}"}[run.end]
    print(f"success: {outcome}")
    h, w = run.frames[0].shape[:2]
    frames = f"{len(run.frames)} frame" + ("" if len(run.frames) == 1 else "s")
    if gif is not None:
        _write_bytes(gif, gif_bytes(run.frames, args.fps))
        print(f"wrote {gif}: {frames} of {w} x {h} pixels")
    if folder is not None:
        digits = max(2, len(str(len(run.frames) - 1)))
        for k, frame in enumerate(run.frames):
            _write_bytes(folder / f"step-{k:0{digits}d}.png", png_bytes(frame))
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
    v = _finite(text)
    if not 0.05 <= v <= 50:
        raise argparse.ArgumentTypeError(f"must be between 0.05 and 50 frames per second, "
                                         f"got {v:g}")
    return v


def _cmd_demo(args: argparse.Namespace) -> int:
    folder = Path(args.out)
    if folder.exists() and not folder.is_dir():
        raise CLIError(f"--out {folder} exists and is not a folder")
    with _output_folder(folder, "--out"):
        png, scene_path = _demo(args, folder)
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
    p.add_argument("--target-aspect", type=_aspect, default=None, metavar="W:H",
                   help="target box of width:height W:H, 0.07 m deep, with the volume of the "
                        "paper's cube (the learned model's targets: 1:2, 1:1, 2:1, 3:1, 4:1)")
    p.add_argument("--occluder-set", choices=("paper", "held-out"), default="paper",
                   help="occluder distribution: the paper's (default) or held-out (prisms, "
                        "taller and wider bodies: for testing learned perception)")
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
    p.add_argument("--grid", type=_grid_count, nargs=3, metavar=("NX", "NY", "NROT"),
                   default=None,
                   help="target poses across the shelf, into it, and rotations (default: the "
                        f"paper's 14 16 8; at most {MAX_GRID_POSES} poses in all)")
    p.add_argument("-o", "--output", required=True, metavar="OCC.npz",
                   help="file to write; the picture goes beside it with the suffix .png")
    p.set_defaults(func=_cmd_occupancy)

    p = sub.add_parser(
        "search", help="push occluders until the target is revealed",
        description="Mechanical search (paper Section IV): observe, compute the target "
                    "occupancy, let the policy choose a push, push in FOSS, and repeat until "
                    "the target is visible enough or the push budget is spent. Prints what "
                    "each push did, or with --json the episode record (success, steps, "
                    "actions, records, end, ...). The scene file is not changed.")
    p.add_argument("scene", metavar="SCENE.json", help="scene file to search")
    p.add_argument("--policy", type=_policy, default="default", metavar="NAME",
                   help="default (the best policy here: reveal), reveal or reveal-N (its "
                        "lookahead N >= 1), or the paper's uniform, dar, der-N for any N >= 1 "
                        "(der-1, der-2, der-3, ...; the lookahead's cost grows quickly with N)")
    add_perception_options(p)
    p.add_argument("--fusion", choices=("min", "poses"), default="min",
                   help="history fusion: the paper's pixel-wise min (default) or the exact "
                        "pose-set intersection")
    p.add_argument("--max-steps", type=_steps, default=10, metavar="N",
                   help="push budget (default %(default)s)")
    p.add_argument("--success", type=_threshold, default=0.9, metavar="F",
                   help="visible fraction of the target that counts as found, in (0, 1] "
                        "(default %(default)s)")
    p.add_argument("--json", action="store_true", help="print the episode record as JSON")
    add_noise_options(p)
    p.set_defaults(func=_cmd_search)

    from .plan_command import add_parser as add_plan

    add_plan(sub)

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
    p.add_argument("--policy", type=_policy, default="default", metavar="NAME",
                   help="default (reveal), reveal-N, or the paper's uniform, dar, der-N "
                        "(as in laxray search)")
    add_perception_options(p)
    add_noise_options(p)
    p.add_argument("--max-steps", type=_grid_count, default=10, metavar="N",
                   help="push budget, at least 1 (default %(default)s)")
    p.add_argument("--success", type=_threshold, default=0.9, metavar="F",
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

    from .bench.command import add_parser as add_benchmark
    from .learn.command import add_parser as add_dataset
    from .learn.command import add_train_parsers
    from .learn.risk_command import add_parser as add_train_risk

    add_benchmark(sub)
    add_dataset(sub)
    add_train_parsers(sub)
    add_train_risk(sub)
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
    from .learn import TorchMissing
    from .scene import SceneError

    parser = build_parser()
    argv = sys.argv[1:] if argv is None else list(argv)
    if not argv:
        sys.stderr.write(parser.format_usage())
        print("laxray: error: no command given; choose one of scene, render, push, demo, "
              "occupancy, search, show, plan, benchmark, dataset, train, evaluate, "
              "train-risk "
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
    except (CLIError, SceneError, TorchMissing) as exc:
        print(f"laxray: error: {exc}", file=sys.stderr)
    except ValueError as exc:  # e.g. a push the physics refuses to consider
        print(f"laxray: error: {exc}", file=sys.stderr)
    except KeyboardInterrupt:
        print("laxray: interrupted", file=sys.stderr)
        return 130
    except BrokenPipeError:  # e.g. `laxray search ... --json | head`: the reader went away
        try:
            devnull = os.open(os.devnull, os.O_WRONLY)
            os.dup2(devnull, sys.stdout.fileno())  # no second error when Python flushes
        except (OSError, ValueError, io.UnsupportedOperation):
            pass
        return 1
    return EXIT_USAGE


if __name__ == "__main__":  # pragma: no cover
    raise SystemExit(main())
