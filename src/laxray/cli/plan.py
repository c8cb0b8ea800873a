"""The ``laxray plan`` command: one step of a robot loop.

Reads the files a camera driver writes (:mod:`laxray.robot.frames_io`), runs
:func:`laxray.robot.plan.plan_step` with the history from the state file, writes the new state and
prints the push as one JSON object. See ``docs/plan.md``.
"""

from __future__ import annotations

import argparse
import json

from ..sim.generate import TARGET_SIZE
from .common import (
    CLIError,
    add_perception_options,
    check_output_file,
    finite_arg,
    json_default,
    perception_name,
    policy_arg,
    positive_arg,
    threshold_arg,
)


def add_parser(sub: argparse._SubParsersAction) -> argparse.ArgumentParser:
    """Add ``plan`` to the ``laxray`` subcommands."""
    p = sub.add_parser(
        "plan", help="plan one push from a real camera frame (a robot loop's step)",
        description="One planning step for a robot: read an RGB-D frame as a camera driver "
                    "writes it, segment it (depth discontinuities, colour target), fuse the "
                    "target occupancy with the history kept in --state, choose a push and "
                    "print it as JSON: direction, distance, start and end in the shelf and "
                    "camera frames, and the blade's waypoints (pre-insertion, insertion, push, "
                    "retract, back-out, home), in the robot base frame with --base-from-camera. "
                    "Call it once per step; --reset starts a new search. Formats and frames: "
                    "docs/plan.md.")
    p.add_argument("--rgb", required=True, metavar="RGB.png", help="8-bit colour image")
    p.add_argument("--depth", required=True, metavar="DEPTH",
                   help="depth: 16-bit PNG in millimetres (0 = no reading) or float .npy in "
                        "metres (NaN = no reading), the ROS REP 118 encodings")
    p.add_argument("--camera", required=True, metavar="CAMERA.json",
                   help="intrinsics (fx fy cx cy or K), image size and camera_to_world, the "
                        "camera's pose in the shelf frame")
    p.add_argument("--shelf", required=True, metavar="SHELF.json",
                   help="the shelf's interior width, depth, height (a scene file works too)")
    p.add_argument("--target-size", type=positive_arg, nargs=3, metavar=("W", "D", "H"),
                   default=list(TARGET_SIZE),
                   help="target box: width across, depth into the shelf, height, metres "
                        "(default the paper's 0.07 m cube)")
    p.add_argument("--policy", type=policy_arg, default="default", metavar="NAME",
                   help="default (endgame, this toolkit's best), reveal, der-2 (the paper's "
                        "best on its robot), dar, der-N, uniform")
    add_perception_options(p)
    p.add_argument("--state", required=True, metavar="STATE.npz",
                   help="the history p' between calls: read if it exists (unless --reset), "
                        "then written")
    p.add_argument("--reset", action="store_true", help="start a new search (ignore --state)")
    p.add_argument("--base-from-camera", default=None, metavar="T.json",
                   help="camera pose in the robot base frame (4 x 4 matrix, or translation "
                        "and quaternion): waypoints in the base frame")
    p.add_argument("--target-visible", action="store_true",
                   help="the target is known to be in view: no target colour is an error")
    p.add_argument("--hue", type=finite_arg, nargs=2, default=None, metavar=("LO", "HI"),
                   help="target hue range in degrees (default 95 160, green)")
    p.add_argument("--min-saturation", type=threshold_arg, default=0.4, metavar="S",
                   help="target colour's smallest saturation, (0, 1] (default 0.4)")
    p.add_argument("--min-value", type=threshold_arg, default=0.08, metavar="V",
                   help="target colour's smallest value (brightness), (0, 1] (default 0.08)")
    p.add_argument("--depth-noise", type=positive_arg, default=None, metavar="SIGMA",
                   help="depth noise at 1 m, metres, growing as depth squared, for the "
                        "segmentation's tolerances (default the PrimeSense model's, 0.0016)")
    p.add_argument("--success", type=threshold_arg, default=0.9, metavar="F",
                   help="estimated visible share of the target at which the search is done "
                        "(status found, no push; default 0.9)")
    p.add_argument("--standoff", type=positive_arg, default=0.10, metavar="M",
                   help="distance in front of the shelf where the blade turns into its lane "
                        "(default 0.10 m)")
    p.add_argument("--home", type=finite_arg, nargs=3, default=None, metavar=("X", "Y", "Z"),
                   help="home position of the blade, shelf frame (default 0, -standoff, "
                        "blade mid-height)")
    p.set_defaults(func=cmd_plan)
    return p


def cmd_plan(args: argparse.Namespace) -> int:
    """Plan one push and print it as JSON."""
    import numpy as np

    from ..perception.frame import TargetColour
    from ..perception.segment import DEFAULT_TARGET_HUE
    from ..robot.frames_io import (
        FrameError,
        read_camera,
        read_depth,
        read_pose,
        read_rgb,
        read_shelf,
    )
    from ..robot.plan import PlanError, PlanState, plan_step

    state_path = check_output_file(args.state)
    perception = perception_name(args)
    try:
        camera = read_camera(args.camera)
        shelf = read_shelf(args.shelf)
        depth = read_depth(args.depth)
        rgb = read_rgb(args.rgb)
        base = read_pose(args.base_from_camera) if args.base_from_camera else None
        state = None
        if not args.reset and state_path.exists():
            state = PlanState.load(state_path)
        colour = TargetColour(tuple(args.hue) if args.hue else DEFAULT_TARGET_HUE,
                              args.min_saturation, args.min_value)
        result, new_state = plan_step(
            depth, rgb, camera, shelf, tuple(args.target_size), policy=args.policy,
            perception=perception, state=state, base_from_camera=base,
            noise=args.depth_noise, colour=colour, target_visible=args.target_visible,
            success=args.success, standoff=args.standoff,
            home=None if args.home is None else np.array(args.home, float))
    except (FrameError, PlanError) as exc:
        raise CLIError(str(exc)) from None
    try:
        new_state.save(state_path)
    except OSError as exc:
        raise CLIError(f"cannot write {state_path}: {exc.strerror or exc}") from None
    result["state"] = str(state_path)
    print(json.dumps(result, default=json_default))
    return 0
