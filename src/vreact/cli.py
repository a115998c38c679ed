"""The ``vreact`` command line: one subcommand per job; each calls a ``main(cfg)`` that is
also callable from Python with a plain dict."""

from __future__ import annotations

import argparse
import sys


def _objects(args) -> None:
    from vreact.world import objects

    objects.main({})


def _calibrate(args) -> None:
    from vreact.task import calibrate

    calibrate.main(vars(args))


def _demo(args) -> None:
    from vreact import demo

    demo.main(vars(args))


def _scenes(args) -> None:
    from vreact.world import room

    room.main(vars(args))


def build_parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(prog="vreact", description=__doc__)
    sub = p.add_subparsers(dest="command", required=True)
    s = sub.add_parser("objects", help="print the per-category physics table")
    s.set_defaults(fn=_objects)
    s = sub.add_parser("scenes", help="print the 30 rooms (size, furniture) or render previews")
    s.add_argument("--render", metavar="DIR", help="write a PNG preview of each room here")
    s.set_defaults(fn=_scenes)
    s = sub.add_parser("calibrate", help="collision shares and reachability with a still drone")
    s.add_argument("--split", default="test", choices=["train", "val", "test"])
    s.add_argument("--throws", type=int, default=1000)
    s.add_argument("--seed", type=int, default=0)
    s.add_argument("--launch-tau", dest="launch_tau", type=float, default=None)
    s.add_argument("--out", default=None, help="directory for calibration.json")
    s.set_defaults(fn=_calibrate)
    s = sub.add_parser("demo", help="throw a few objects at a still drone, write videos")
    s.add_argument("--out", default="runs/demo")
    s.add_argument("--throws", type=int, default=4)
    s.add_argument("--seed", type=int, default=0)
    s.add_argument("--image-size", dest="image_size", type=int, default=64)
    s.set_defaults(fn=_demo)
    return p


def main(argv: list[str] | None = None) -> int:
    args = build_parser().parse_args(argv)
    try:
        args.fn(args)
    except (ValueError, FileNotFoundError) as e:
        print(f"vreact {args.command}: error: {e}", file=sys.stderr)
        return 2
    return 0


if __name__ == "__main__":
    sys.exit(main())
