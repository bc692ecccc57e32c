"""``rpam animate MODEL ...``: the soil element, its Mohr circles and theta_T(theta_D) as a GIF,
or one frame as a PNG.

The model and flow flags are those of ``rpam solve`` (taken from its parser, so the two
commands cannot drift apart); matplotlib and Pillow are imported only when a frame is drawn.
"""

from __future__ import annotations

import argparse

from . import solve as _cli_solve

DEFAULT_OUT = "anim.gif"
#: Flags of ``rpam solve`` that are not settings of the solution.
_NOT_SOLVE = {"help", "output"}


def _solve_actions():
    """The argparse actions of ``rpam solve``'s model and settings (not -h, not -o)."""
    subparsers = argparse.ArgumentParser(add_help=False).add_subparsers()
    _cli_solve.add_parser(subparsers)
    return [a for a in subparsers.choices["solve"]._actions if a.dest not in _NOT_SOLVE]


def add_parser(sub):
    from .._plotting.animate import DEFAULT_FPS, DEFAULT_FRAMES, DEFAULT_SIZE, FPS_RANGE, FRAMES_RANGE, SIZE_RANGE

    p = sub.add_parser(
        "animate",
        help="animate one model's soil element as a GIF (or one frame as PNG)",
        description="Solve one model (the flags of 'rpam solve') and draw, frame by frame, the "
        "element deformed by F(t) with its velocity arrows, the strain-rate axes theta_D, the "
        "stress axes theta_T and slip lines S1, S2 (the wedge theta_D -/+ phi/2 for "
        "free-rotating), the stress and strain-rate Mohr circles, and theta_T against theta_D. "
        "--out ending in .gif writes the animation over [0, t_end]; ending in .png, the frame "
        "at --t. coaxial without --phi is drawn for phi = 35 deg. Angles in degrees, times in "
        "seconds. Needs matplotlib: pip install 'rpam[plot]'.",
    )
    solve_actions = _solve_actions()
    for action in solve_actions:  # shared as argparse's parents= shares them
        p._add_action(action)
    p.add_argument("-o", "--out", default=DEFAULT_OUT, metavar="FILE",
                   help=f"file to write, .gif or .png (default: {DEFAULT_OUT})")
    p.add_argument("--fps", default=str(DEFAULT_FPS), metavar="FPS",
                   help=f"GIF frames per second [1/s], {FPS_RANGE[0]} <= fps <= {FPS_RANGE[1]} "
                   f"(default: {DEFAULT_FPS})")
    p.add_argument("--frames", default=str(DEFAULT_FRAMES), metavar="N",
                   help=f"number of GIF frames, evenly spaced over [0, t_end], "
                   f"{FRAMES_RANGE[0]} <= N <= {FRAMES_RANGE[1]} and at most --n-points "
                   f"(default: {DEFAULT_FRAMES})")
    p.add_argument("--size", default="x".join(map(str, DEFAULT_SIZE)), metavar="WxH",
                   help=f"frame size [px], W and H each {SIZE_RANGE[0]}..{SIZE_RANGE[1]}, at most "
                   f"2400x1600 pixels (default: {DEFAULT_SIZE[0]}x{DEFAULT_SIZE[1]})")
    p.add_argument("--t", metavar="T",
                   help="with a .png: the frame's time [s], 0 <= T <= t_end (default: 0)")
    p.set_defaults(run=run, solve_settings=[a.dest for a in solve_actions if a.dest != "model"])


def _number(text):
    """``text`` as an int or a float; unchanged when it is neither (the checks then refuse it
    with the allowed range)."""
    for kind in (int, float):
        try:
            return kind(text)
        except ValueError:
            pass
    return text


def run(args):
    from .._plotting.animate import _check_fps, _check_frames, _check_out, _check_size, animate
    from .._solving.validate import ParameterError

    t = None
    if args.t is not None:
        t = _number(args.t)
        if isinstance(t, str):
            raise ParameterError("t", args.t, f"a time [s], 0 <= t <= t_end (here {args.t_end:g})")
    # every flag of the picture first: a bad one costs no solve and touches no file
    kind = _check_out(args.out, t)
    fps = _check_fps(_number(args.fps))
    frames = _check_frames(_number(args.frames))
    size = _check_size(args.size)
    settings = {name: getattr(args, name) for name in args.solve_settings}
    kw = dict(fps=fps, frames=frames) if kind == "gif" else dict(t=t)
    animate(args.model, args.out, size=size, **kw, **settings)
    return 0
