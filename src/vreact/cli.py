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


def _evaluate(args) -> None:
    from vreact.eval import evaluate

    evaluate.main(vars(args))


def _table(args) -> None:
    from vreact.eval import table

    table.main(vars(args))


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
    s = sub.add_parser("demo", help="the oracle catching a few test throws: videos + table")
    s.add_argument("--out", default="runs/demo")
    s.add_argument("--throws", type=int, default=6)
    s.add_argument("--agents", default="oracle", help="comma-separated agent names")
    s.add_argument("--n-samples", dest="n_samples", type=int, default=1000)
    s.add_argument("--seed", type=int, default=0)
    s.add_argument("--image-size", dest="image_size", type=int, default=64)
    s.set_defaults(fn=_demo)
    s = sub.add_parser("evaluate", help="evaluate an agent on K throws x R repeats (resumable)")
    s.add_argument("--agent", required=True, help="oracle, still, random, ...")
    s.add_argument("--split", default="test", choices=["val", "test"])
    s.add_argument("--episodes", type=int, default=100, help="K throws (the same every repeat)")
    s.add_argument("--n-samples", dest="n_samples", type=int, default=1000, help="N")
    s.add_argument("--horizon", type=int, default=3, help="H")
    s.add_argument("--seed", type=int, default=0)
    s.add_argument("--repeats", type=int, default=1, help="R runs over the same K throws")
    s.add_argument("--workers", type=int, default=1, help="parallel episodes (1: in-process)")
    s.add_argument("--out", required=True, help="run directory (resumed if it exists)")
    s.add_argument("--backend", default="process", choices=["process", "ray"])
    s.add_argument("--ray-address", dest="ray_address", default=None)
    s.add_argument("--mobility", type=float, default=1.0)
    s.add_argument("--movement-noise", dest="movement_noise", type=float, default=0.0)
    s.add_argument(
        "--camera-mode", dest="camera_mode", default="agent", choices=["agent", "fixed", "oracle"]
    )
    s.add_argument("--image-size", dest="image_size", type=int, default=64)
    s.add_argument("--categories", default=None, help="comma list, or seen / unseen")
    s.add_argument("--cost", default="l1", choices=["l1", "l2"])
    s.add_argument("--sampler", default="uniform", choices=["uniform", "discrete"])
    s.add_argument("--device", default="cpu", help="planner device (cpu, cuda)")
    s.add_argument("--no-progress", dest="progress", action="store_false")
    s.set_defaults(fn=_evaluate)
    s = sub.add_parser("table", help="markdown results table (method x N) from run directories")
    s.add_argument("dirs", nargs="+", metavar="DIR")
    s.set_defaults(fn=_table)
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
