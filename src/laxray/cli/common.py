"""What every ``laxray`` command shares: the error it raises, argument types, the perception and
sensor options, and output files written safely.

A command module imports from here and from the package's libraries, never from another
command module, and nothing outside :mod:`laxray.cli` imports the CLI. A bad argument or input
raises :class:`CLIError` (or an ``argparse.ArgumentTypeError`` from a type), which
:func:`laxray.cli.main` prints as one line with exit status 2.
"""

from __future__ import annotations

import argparse
import contextlib
import math
import os
import sys
import tempfile
from collections.abc import Callable, Iterator, Sequence
from pathlib import Path
from typing import Any

#: Exit status of a bad argument or a bad input.
EXIT_USAGE = 2
MAX_OCCLUDERS = 30
#: Most target poses ``--grid`` may enumerate (each takes some 12 kB at 256 x 256 pixels).
MAX_GRID_POSES = 50_000


class CLIError(Exception):
    """A problem with the command line or its inputs; the message is shown to the user."""


class UsageError(CLIError):
    """A parse error, with the usage line to print before it."""

    def __init__(self, usage: str, message: str) -> None:
        super().__init__(message)
        self.usage = usage


class Parser(argparse.ArgumentParser):
    """An ArgumentParser that raises instead of exiting, so :func:`main` returns a status."""

    def error(self, message: str):  # type: ignore[override]
        raise UsageError(self.format_usage(), message)


# ---------------------------------------------------------------------------------------------
# argument types


def occluders_arg(text: str) -> int:
    try:
        n = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"must be an integer, got {text!r}") from None
    if not 0 <= n <= MAX_OCCLUDERS:
        raise argparse.ArgumentTypeError(f"must be between 0 and {MAX_OCCLUDERS}, got {n}")
    return n


def seed_arg(text: str) -> int:
    try:
        n = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"must be an integer, got {text!r}") from None
    if n < 0:
        raise argparse.ArgumentTypeError(f"must be a non-negative integer, got {n}")
    return n


def body_id_arg(text: str) -> int:
    try:
        n = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"must be an integer body id, got {text!r}") from None
    if n < 1:
        raise argparse.ArgumentTypeError(f"body ids are integers >= 1, got {n}")
    return n


def finite_arg(text: str) -> float:
    try:
        v = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"must be a number, got {text!r}") from None
    if not math.isfinite(v):
        raise argparse.ArgumentTypeError(f"must be a finite number, got {text!r}")
    return v


def fraction_arg(text: str) -> float:
    v = finite_arg(text)
    if not 0.0 <= v <= 1.0:
        raise argparse.ArgumentTypeError(f"must be between 0 and 1, got {v:g}")
    return v


def positive_arg(text: str) -> float:
    v = finite_arg(text)
    if v <= 0:
        raise argparse.ArgumentTypeError(f"must be positive (metres), got {v:g}")
    return v


def distance_arg(text: str) -> float:
    v = finite_arg(text)
    if v < 0:
        raise argparse.ArgumentTypeError(f"must be a non-negative distance in metres, got {v:g}")
    return v


def positive_int_arg(text: str) -> int:
    try:
        n = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"must be a positive integer, got {text!r}") from None
    if n < 1:
        raise argparse.ArgumentTypeError(f"must be a positive integer, got {n}")
    return n


def steps_arg(text: str) -> int:
    try:
        n = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"must be an integer, got {text!r}") from None
    if n < 0:
        raise argparse.ArgumentTypeError(f"must be a non-negative number of pushes, got {n}")
    return n


def threshold_arg(text: str) -> float:
    v = finite_arg(text)
    if not 0.0 < v <= 1.0:
        raise argparse.ArgumentTypeError(f"must be a visible fraction in (0, 1], got {v:g}")
    return v


def known_policies(extra: Sequence[str] = ()) -> str:
    """The registered policy names and ``extra`` ones, patterns written readably (``der-N``)."""
    import re

    from ..policy.base import available

    names, pattern = [], False
    for name in [*available(), *extra]:
        readable = re.sub(r"\(\\d\+\)", "N", name)
        pattern |= readable != name
        names.append(readable)
    return ", ".join(names) + (", where N is a positive integer" if pattern else "")


def policy_arg(text: str, extra: Sequence[str] = ()) -> str:
    """A policy name (``default`` is given as the policy it stands for); ``extra``: further
    names the command accepts, listed with the known ones when ``text`` is none of them."""
    from ..policy.base import make_policy

    try:
        policy = make_policy(text)
    except ValueError as exc:
        if str(exc).startswith("unknown policy"):
            raise argparse.ArgumentTypeError(
                f"unknown policy {text!r} (known: {known_policies(extra)})") from None
        raise argparse.ArgumentTypeError(f"policy {text!r}: {exc}") from None
    return policy.name  # "default" is recorded as the policy it stands for


def perception_arg(text: str) -> str:
    from ..perception.factory import PERCEPTIONS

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
    p.add_argument("--noise-seed", type=seed_arg, default=0, metavar="S",
                   help="seed of the sensor noise (default 0)")


def add_perception_options(p: argparse.ArgumentParser) -> None:
    """``--perception`` and ``--weights`` (shared by occupancy, search and benchmark)."""
    p.add_argument("--perception", type=perception_arg, default="exact", metavar="NAME",
                   help="occupancy model: exact (pose enumeration; the default) or learned "
                        "(the occupancy network; needs torch: pip install 'laxray[learn]')")
    p.add_argument("--weights", default=None, metavar="FILE",
                   help="network weights for --perception learned (default: the ones shipped "
                        "with laxray)")


def check_weights_option(args: argparse.Namespace) -> None:
    if args.weights is not None and args.perception != "learned":
        raise CLIError("--weights is for --perception learned")


def perception_name(args: argparse.Namespace) -> str:
    """The perception ``--perception``/``--weights`` name as a string for workers and records:
    ``exact``, ``learned`` (the shipped network) or ``learned:<absolute weights path>``."""
    check_weights_option(args)
    if args.weights is not None:
        return f"learned:{Path(args.weights).resolve()}"
    return args.perception


def make_cli_perception(args: argparse.Namespace, fusion: str = "min",
                        allow_missing: bool = False):
    """The perception ``--perception``/``--weights`` ask for, built now (before long work), with
    a missing torch or a bad weights file reported as a :class:`CLIError`; ``allow_missing``
    as :func:`laxray.search.make_perception` (for a noisy sensor's frames)."""
    from ..learn import TorchMissing
    from ..perception.factory import make_perception

    check_weights_option(args)
    try:
        return make_perception(args.perception, fusion, args.weights, allow_missing)
    except (TorchMissing, ValueError) as exc:
        raise CLIError(str(exc)) from None


def grid_spec(values: Sequence[int] | None):
    """The ``GridSpec`` of ``--grid NX NY NROT`` (the default enumeration when not given)."""
    from ..perception.occupancy import DEFAULT_GRID, GridSpec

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


def json_default(obj):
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


def check_output_file(path: str | os.PathLike) -> Path:
    """Fail early, before any long work, when ``path`` cannot be written."""
    p = Path(path)
    if p.is_dir():
        raise CLIError(f"output {p} is a folder; give a file name")
    check_output_folder(p.parent if str(p.parent) else Path("."), what=f"output {p}")
    return p


def check_output_folder(folder: Path, what: str | None = None) -> None:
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
def output_folder(folder: Path, what: str) -> Iterator[None]:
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
        check_output_folder(folder, what=what)
        yield
    except BaseException:
        for p in created:
            try:
                p.rmdir()  # only succeeds when nothing was written
            except OSError:
                break
        raise


def write_bytes(path: Path, data: bytes) -> None:
    from ..scene import write_atomic

    try:
        write_atomic(path, data)
    except OSError as exc:
        raise CLIError(f"cannot write {path}: {exc.strerror or exc}") from None


def save_scene_file(scene, path: Path) -> None:
    from ..scene import save_scene

    try:
        save_scene(scene, path)
    except OSError as exc:
        raise CLIError(f"cannot write {path}: {exc.strerror or exc}") from None


def old_content(path: Path) -> bytes | None:
    """What ``path`` holds now (None when it is no file), to put back if a later write fails."""
    try:
        return path.read_bytes() if path.is_file() else None
    except OSError:
        return None


def restore(path: Path, old: bytes | None) -> None:
    """Undo a write: put the old content back, or remove a file that was not there."""
    from ..scene import write_atomic

    try:
        if old is None:
            path.unlink(missing_ok=True)
        else:
            write_atomic(path, old)
    except OSError:
        pass


def load_scene_file(path: str):
    from ..scene import load_scene

    return load_scene(path)  # SceneError carries a full message


def percent(v: float) -> str:
    """A visible fraction as a percentage, rounded down (89.96 % never reads as 90 %)."""
    return f"{math.floor(v * 1000 + 1e-9) / 10:.1f}%"


def check_out_folder(folder: Path, what: str = "--out") -> None:
    """Fail early when a result folder (which may not exist yet) cannot be made or written."""
    probe_dir = folder
    while not probe_dir.exists():
        probe_dir = probe_dir.parent
    if not probe_dir.is_dir():
        raise CLIError(f"{what}: {probe_dir} is not a folder")
    if folder.exists() and not folder.is_dir():
        raise CLIError(f"{what}: {folder} is not a folder")
    try:
        fd, probe = tempfile.mkstemp(dir=probe_dir, prefix=".laxray-probe.", suffix=".tmp")
    except OSError as exc:
        raise CLIError(f"{what}: cannot write to {probe_dir}: {exc.strerror or exc}") from None
    os.close(fd)
    os.unlink(probe)


def add_run_options(p: argparse.ArgumentParser) -> None:
    """``--workers``, ``--backend``, ``--address`` and ``--no-progress``, for every command
    that runs in parallel locally or on Ray."""
    p.add_argument("--workers", type=positive_int_arg, default=None, metavar="N",
                   help="local worker processes (default: one per core)")
    p.add_argument("--backend", choices=("local", "ray"), default="local",
                   help="local process pool (default) or Ray tasks")
    p.add_argument("--address", default=None,
                   help="Ray cluster address (with --backend ray; default: start a local Ray)")
    p.add_argument("--no-progress", action="store_true", help="no progress bar")


def check_run_options(args: argparse.Namespace) -> None:
    """Refuse ``--backend ray`` without Ray and ``--address`` without ``--backend ray``."""
    from ..bench import ray_available

    if args.backend == "ray" and not ray_available():
        raise CLIError("--backend ray needs Ray: pip install 'laxray[ray]'")
    if args.address and args.backend != "ray":
        raise CLIError("--address is for --backend ray")


def plural(n: int, noun: str, many: str | None = None) -> str:
    """``1 episode``, ``2 episodes`` (``many`` for an irregular plural)."""
    return f"{n} {noun if n == 1 else (many or noun + 's')}"


def add_world_options(p: argparse.ArgumentParser) -> None:
    """``--world``, ``--friction`` and ``--friction-range`` (search, show, benchmark)."""
    from ..sim.world import WORLDS

    p.add_argument("--world", choices=WORLDS, default="foss",
                   help="where the pushes happen and are judged: foss (the first-order world "
                        "the policies plan with; the default) or mujoco (contact physics with "
                        "friction and a force-limited blade; pip install 'laxray[mujoco]'; "
                        "docs/worlds.md)")
    p.add_argument("--friction", type=positive_arg, default=None, metavar="MU",
                   help="with --world mujoco: sliding friction of every contact (default 0.3, "
                        "wood on wood)")
    p.add_argument("--friction-range", type=positive_arg, nargs=2, default=None,
                   metavar=("LO", "HI"),
                   help="with --world mujoco: draw the sliding friction of each episode from "
                        "U(LO, HI), seeded by the episode")


def world_options(args: argparse.Namespace) -> tuple[str, dict[str, Any]]:
    """The world ``--world`` names and its options, checked: ``(name, options)``."""
    name = args.world
    options: dict[str, Any] = {}
    if args.friction is not None and args.friction_range is not None:
        raise CLIError("give either --friction or --friction-range")
    if name == "foss":
        if args.friction is not None or args.friction_range is not None:
            raise CLIError("--friction and --friction-range are for --world mujoco (FOSS is "
                           "frictionless)")
        return name, options
    if args.friction is not None:
        options["friction"] = args.friction
    if args.friction_range is not None:
        lo, hi = args.friction_range
        if lo > hi:
            raise CLIError(f"--friction-range {lo:g} {hi:g}: LO must not exceed HI")
        options["friction_range"] = (lo, hi)
    return name, options


def make_cli_world(world: str, options: dict[str, Any] | None = None):
    """Build the world (a name with ``options``, or a spec such as ``"mujoco:friction=0.3"``)
    now, before any long work, a missing MuJoCo or GL as a :class:`CLIError` that names the
    fix."""
    from ..sim.world import make_world, parse_world_spec

    name = parse_world_spec(world)[0]
    try:
        return make_world(world, **(options or {}))
    except ImportError as exc:
        raise CLIError(f"the {name} world cannot be loaded ({exc}); pip install "
                       f"'laxray[{name}]'") from None
    except (RuntimeError, ValueError) as exc:
        raise CLIError(str(exc)) from None


def condition_arg(text: str) -> str:
    """A benchmark condition's name (``laxray.bench.conditions``); an unknown one is refused
    with the known ones named."""
    from ..bench.conditions import get_condition

    try:
        return get_condition(text).name
    except ValueError as exc:
        raise argparse.ArgumentTypeError(str(exc)) from None


#: Most occluders of a benchmark scene.
MAX_BENCH_COUNT = 20


def bench_count_arg(text: str) -> int:
    """An occluder count of the benchmark, 1 to :data:`MAX_BENCH_COUNT`."""
    try:
        n = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"occluder count must be an integer, got {text!r}") \
            from None
    if not 1 <= n <= MAX_BENCH_COUNT:
        raise argparse.ArgumentTypeError(
            f"occluder count must be between 1 and {MAX_BENCH_COUNT}, got {n}")
    return n


def bench_policy_arg(text: str) -> str:
    """A policy of the benchmark: a registered policy or ``oracle``."""
    if text.lower() == "oracle":
        return "oracle"
    return policy_arg(text, extra=("oracle",))


def scene_count(args: argparse.Namespace) -> int:
    """Scenes per count from ``--scenes`` / ``--quick`` (the paper's 200 by default)."""
    from ..bench.runner import PAPER_SCENES, QUICK_SCENES

    if args.quick and args.scenes is not None:
        raise CLIError("give either --quick or --scenes")
    return args.scenes or (QUICK_SCENES if args.quick else PAPER_SCENES)


def checked_perception(args: argparse.Namespace, fusion: str = "min") -> str:
    """:func:`perception_name`, with torch and a learned network's weights loaded once now,
    so that a missing torch or a bad weights file fails before any long work."""
    perception = perception_name(args)
    if perception != "exact":
        make_cli_perception(args, fusion)
    return perception


def command_line(command: str) -> str:
    """The command line as it was typed (for a run's records), ``laxray COMMAND`` when this
    process was not started as that command (the Python API, tests)."""
    import shlex

    args = sys.argv[1:]
    return "laxray " + shlex.join(args) if args[:1] == [command] else f"laxray {command}"


# the training commands (train-risk, train-pose)


def add_training_scene_options(p: argparse.ArgumentParser, default_out: str,
                               seeds: Sequence[int], counts: Sequence[int],
                               conditions: Sequence[str], scenes: int,
                               conditions_help: str) -> None:
    """``--out``, ``--seeds``, ``--counts``, ``--conditions`` and ``--scenes`` of a training
    command, with its defaults (``conditions_help``: which conditions it may search)."""
    p.add_argument("--out", default=default_out, metavar="FILE.json",
                   help=f"model file to write (default {default_out})")
    p.add_argument("--seeds", type=seed_arg, nargs="+", default=list(seeds), metavar="S",
                   help=f"root seeds of the scenes (default: {' '.join(map(str, seeds))})")
    p.add_argument("--counts", type=positive_int_arg, nargs="+", default=list(counts),
                   metavar="N", help=f"occluder counts (default: {' '.join(map(str, counts))})")
    p.add_argument("--conditions", nargs="+", default=list(conditions), metavar="NAME",
                   help=f"named conditions whose scenes are searched, {conditions_help}")
    p.add_argument("--scenes", type=positive_int_arg, default=scenes, metavar="N",
                   help="scenes per condition, seed and count (default %(default)s)")


def add_training_run_options(p: argparse.ArgumentParser) -> None:
    """``--workers`` and ``--no-progress`` of a training command (local processes only)."""
    p.add_argument("--workers", type=positive_int_arg, default=None, metavar="N",
                   help="worker processes (default: all cores)")
    p.add_argument("--no-progress", action="store_true", help="no progress bar")


def check_model_out(path: str, example: str) -> Path:
    """``--out`` of a training command as a path, refused early when it names a folder or lies
    in a folder that does not exist (``example``: a file name to suggest)."""
    out = Path(path)
    if out.is_dir():
        raise CLIError(f"--out {out} is a folder; give a file name such as {out / example}")
    if not out.parent.is_dir():
        raise CLIError(f"--out {out}: folder {out.parent} does not exist")
    return out


def check_l2(value: float) -> None:
    """Refuse a weight penalty that is not a finite number >= 0."""
    if not (math.isfinite(value) and value >= 0):
        raise CLIError(f"--l2 must be a number >= 0, got {value}")


def run_training(name: str, total: int, no_progress: bool,
                 fit: Callable[[Callable[[int], None] | None, str], Any]) -> Any:
    """``fit(progress, command)`` under a progress bar over ``total`` scenes (unless
    ``no_progress``), with the command line as the model records it (:func:`command_line`);
    its ValueError becomes a one-line CLI error."""
    bar = None
    if not no_progress:
        from tqdm import tqdm

        bar = tqdm(total=total, unit="scene", desc=name, dynamic_ncols=True)
    try:
        return fit(bar.update if bar else None, command_line(name))
    except ValueError as exc:
        raise CLIError(str(exc)) from None
    finally:
        if bar is not None:
            bar.close()
