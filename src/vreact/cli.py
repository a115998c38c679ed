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
    from vreact.task import scenes

    scenes.main(vars(args))


def _evaluate(args) -> None:
    from vreact.eval import evaluate

    evaluate.main(vars(args))


def _table(args) -> None:
    from vreact.eval import table

    table.main(vars(args))


def _throws(args) -> None:
    from vreact.task import table

    table.main(vars(args))


def _generate(args) -> None:
    from vreact.data import generate

    generate.main(vars(args))


def _stats(args) -> None:
    from vreact.data import stats

    stats.main(vars(args))


def _export(args) -> None:
    from vreact import export

    export.main(vars(args))


def _add_export_command(sub) -> None:
    s = sub.add_parser(
        "export",
        help="recorded episodes (vreact generate) as a robomimic HDF5 or a LeRobot dataset",
        description="Export the HDF5 shards of `vreact generate` for other tools: robomimic "
        "(one HDF5 file: data/demo_N, mask/train and mask/valid, loads with robomimic's "
        "SequenceDataset) or lerobot (a LeRobot v3.0 dataset directory: meta/, parquet, one "
        "mp4 per episode at 50 fps; loads with lerobot's LeRobotDataset). Each frame is the "
        "one the drone saw when it chose the action beside it.",
    )
    s.add_argument("--format", required=True, choices=["robomimic", "lerobot"])
    s.add_argument("data", metavar="DATA", help="dataset directory (vreact generate --out)")
    s.add_argument("out", metavar="OUT", help="robomimic: the .hdf5 file; lerobot: a directory")
    s.add_argument(
        "--valid-fraction",
        dest="valid_fraction",
        type=float,
        default=0.1,
        help="share of episodes in the validation split (every k-th episode)",
    )
    s.add_argument("--overwrite", action="store_true", help="replace OUT if it exists")
    s.set_defaults(fn=_export)


def _add_data_commands(sub) -> None:
    """``throws``, ``generate`` and ``stats``: the throw dataset (vreact.data)."""
    s = sub.add_parser(
        "throws",
        help="write the canonical throw table (30K throws, parquet)",
        description="Write the throw table: 20K train / 5K val / 5K test throws (ids 0-19999, "
        "20000-24999, 25000-29999), uniform over the 20 categories, plus the unseen-category "
        "split (column unseen_split). Deterministic from --seed (0: the canonical table).",
    )
    s.add_argument("--out", required=True, help="parquet file to write")
    s.add_argument("--seed", type=int, default=0)
    s.set_defaults(fn=_throws)
    from vreact.data.mix import __doc__ as policy_doc

    s = sub.add_parser(
        "generate",
        help="record episodes (frames + states) into HDF5 shards (parallel, resumable)",
        description="Record episodes k = 0..K-1 of a split (throw k of the split in the throw "
        "table) into OUT/shard_{w}.h5, one shard per worker. Rerunning the same command "
        "resumes; a different config is refused.",
        epilog=policy_doc,
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    s.add_argument("--split", default="train", choices=["train", "val", "test"])
    s.add_argument("--episodes", type=int, default=100, help="K: the first K throws of the split")
    s.add_argument(
        "--policy",
        default="mixed",
        choices=["oracle", "still", "random", "mixed", "learner"],
        help="behavior policy (default mixed, see below)",
    )
    s.add_argument("--workers", type=int, default=1, help="parallel recorders (1: in-process)")
    s.add_argument("--out", required=True, help="dataset directory (resumed if it exists)")
    s.add_argument("--seed", type=int, default=0, help="env and policy seeds of every episode")
    s.add_argument("--image-size", dest="image_size", type=int, default=64)
    s.add_argument("--n-samples", dest="n_samples", type=int, default=1000, help="oracle MPC N")
    s.add_argument("--horizon", type=int, default=3, help="oracle MPC H")
    s.add_argument("--forecaster", default=None, help="forecaster run the learner policy flies")
    s.add_argument(
        "--camera-offset-deg",
        dest="camera_offset_deg",
        type=float,
        default=None,
        help="mixed policy: std (deg) of the camera's angular offset from the object",
    )
    s.add_argument("--movement-noise", dest="movement_noise", type=float, default=0.0)
    s.add_argument("--categories", default=None, help="only these (comma list, seen, unseen)")
    s.add_argument("--table", default=None, help="throw table parquet (default: canonical)")
    _add_backend(s)
    s.add_argument(
        "--min-free-mb",
        dest="min_free_mb",
        type=float,
        default=1024,
        help="stop when the disk has less free space than this (MB)",
    )
    s.add_argument("--repair", action="store_true", help="set damaged shards/episodes aside")
    s.add_argument("--verify", action="store_true", help="check every array's CRC on resume")
    s.add_argument("--no-progress", dest="progress", action="store_false")
    s.set_defaults(fn=_generate)
    s = sub.add_parser("stats", help="per-category dataset statistics (text + PNG plots)")
    s.add_argument("dir", metavar="DIR", help="dataset directory (vreact generate --out)")
    s.add_argument("--out", default=None, help="where to write the PNGs (default: DIR/stats)")
    s.set_defaults(fn=_stats)


def _train(args) -> None:
    cfg = {
        k: v
        for k, v in vars(args).items()
        if k not in ("command", "fn", "what", "train_fn") and v is not None
    }
    args.train_fn(cfg)


def _train_forecaster(cfg: dict) -> None:
    from vreact.train import forecaster

    forecaster.main(cfg)


def _train_sampler(cfg: dict) -> None:
    from vreact.train import sampler

    sampler.main(cfg)


def _train_modelfree(cfg: dict) -> None:
    from vreact.train import modelfree

    modelfree.main(cfg)


def _evaluate_forecaster(args) -> None:
    from vreact.eval import forecaster as evaluate

    evaluate.main(vars(args))


def _add_backend(s, default: str | None = "process", help: str | None = None) -> None:
    """``--backend`` / ``--ray-address`` of every parallel command (one place for both)."""
    s.add_argument("--backend", default=default, choices=["process", "ray"], help=help)
    s.add_argument("--ray-address", dest="ray_address", default=None, help="HOST:PORT")


def _add_train_backend(s) -> None:
    """``--backend`` / ``--ray-address`` of ``train forecaster`` and ``train modelfree``."""
    _add_backend(
        s,
        default=None,
        help="ray: the whole training runs as one Ray task (a CPU per torch thread and "
        "process, for modelfree a GPU under --device cuda) on this process's torch threads (the "
        "same weights); on a cluster, --out and the data must be on a path every node mounts",
    )


def _add_train_forecaster(tsub) -> None:
    s = tsub.add_parser("forecaster", help="the forecaster (or the CPP baseline)")
    s.add_argument("--data", required=True, help="training recordings (vreact generate)")
    s.add_argument("--val-data", dest="val_data", default=None, help="validation recordings")
    s.add_argument("--preset", default="cpu", choices=["cpu", "paper"])
    s.add_argument("--out", required=True, help="run directory (resumed if it exists)")
    s.add_argument("--heads", default=None, help="'position' trains the CPP baseline")
    s.add_argument("--iterations", type=int, default=None)
    s.add_argument("--batch-size", dest="batch_size", type=int, default=None)
    s.add_argument("--lr", type=float, default=None)
    s.add_argument("--val-every", dest="val_every", type=int, default=None)
    s.add_argument("--workers", type=int, default=None, help="DataLoader workers")
    s.add_argument("--seed", type=int, default=None)
    s.add_argument("--init", default=None, help="start from this forecaster run (fine-tune)")
    s.add_argument(
        "--frame",
        default=None,
        choices=["camera", "world", "ray"],
        help="output frame of the heads: world (the paper's direct regression), camera "
        "(regressed ray + depth on the known camera pose) or ray (a heatmap detects the "
        "object in the image; its ray + a regressed depth, blended with a world regression "
        "by a visibility logit)",
    )
    s.add_argument(
        "--state-inputs",
        dest="state_inputs",
        default=None,
        choices=["pose", "full"],
        help="drone-state entries the forecaster sees: pose (position, camera angles) or "
        "full (+ velocity, acceleration: the paper's)",
    )
    s.add_argument("--image-size", dest="image_size", type=int, default=None)
    s.add_argument(
        "--backbone", default=None, choices=["small_cnn", "keypoint_cnn", "mobilenet_v2"]
    )
    _add_train_backend(s)
    s.set_defaults(fn=_train, train_fn=_train_forecaster)


def _add_train_sampler(tsub) -> None:
    s = tsub.add_parser("sampler", help="the learned action sampler (actor-critic)")
    s.add_argument("--forecaster", required=True, help="frozen forecaster run directory")
    s.add_argument("--out", required=True, help="run directory (resumed if it exists)")
    s.add_argument("--preset", default="cpu", choices=["cpu", "paper"])
    s.add_argument("--updates", type=int, default=None)
    s.add_argument("--episodes-per-update", dest="episodes_per_update", type=int, default=None)
    s.add_argument("--workers", type=int, default=None, help="rollout worker processes")
    _add_backend(s, default=None, help="rollouts on")
    s.add_argument("--n-samples", dest="n_samples", type=int, default=None, help="N in training")
    s.add_argument("--horizon", type=int, default=None)
    s.add_argument("--lr", type=float, default=None)
    s.add_argument("--entropy-weight", dest="entropy_weight", type=float, default=None)
    s.add_argument("--imitation-weight", dest="imitation_weight", type=float, default=None)
    s.add_argument(
        "--teacher-samples",
        dest="teacher_samples",
        type=int,
        default=None,
        help="N of the uniform teacher planner (imitation term)",
    )
    s.add_argument("--val-every", dest="val_every", type=int, default=None)
    s.add_argument("--val-episodes", dest="val_episodes", type=int, default=None)
    s.add_argument("--mobility", type=float, default=None)
    s.add_argument(
        "--movement-noise",
        dest="movement_noise",
        type=float,
        default=None,
        help="std of the drone's per-step displacement noise in the rollouts (m)",
    )
    s.add_argument(
        "--categories", default=None, help="rollout categories: comma list, seen or unseen"
    )
    s.add_argument(
        "--image-size",
        dest="image_size",
        type=int,
        default=None,
        help="ego frame size of the rollouts (px; the forecaster's)",
    )
    s.add_argument("--seed", type=int, default=None)
    s.set_defaults(fn=_train, train_fn=_train_sampler)


def _add_train_modelfree(tsub) -> None:
    s = tsub.add_parser("modelfree", help="the model-free baseline (A2C / PPO, SB3)")
    s.add_argument("--out", required=True, help="run directory (resumed if it exists)")
    s.add_argument("--algo", default=None, choices=["a2c", "ppo"])
    s.add_argument("--preset", default="cpu", choices=["cpu", "paper"])
    s.add_argument("--total-timesteps", dest="total_timesteps", type=int, default=None)
    s.add_argument("--n-envs", dest="n_envs", type=int, default=None, help="env processes")
    s.add_argument("--n-steps", dest="n_steps", type=int, default=None, help="rollout length")
    s.add_argument("--lr", dest="learning_rate", type=float, default=None)
    s.add_argument("--ent-coef", dest="ent_coef", type=float, default=None)
    s.add_argument("--backbone", default=None, choices=["small_cnn", "mobilenet_v2"])
    s.add_argument("--image-size", dest="image_size", type=int, default=None)
    s.add_argument(
        "--checkpoint-every",
        dest="checkpoint_every",
        type=int,
        default=None,
        help="env steps between checkpoints and learning-curve rows",
    )
    s.add_argument("--norm", default=None, choices=["group", "batch"])
    s.add_argument(
        "--start-method", dest="start_method", default=None, choices=["spawn", "forkserver"]
    )
    s.add_argument("--device", default=None, help="policy device (auto, cpu, cuda)")
    s.add_argument("--seed", type=int, default=None)
    s.add_argument("--no-progress", dest="progress", action="store_false", default=None)
    _add_train_backend(s)
    s.set_defaults(fn=_train, train_fn=_train_modelfree)


def _train_long_head(cfg: dict) -> None:
    from vreact.train import long_head

    long_head.main(cfg)


def _add_train_long_head(tsub) -> None:
    s = tsub.add_parser(
        "long-head",
        help="ours-long's learned correction to its ballistic rollout (records, then fits)",
    )
    s.add_argument("--out", required=True, help="run directory (resumed if it exists)")
    s.add_argument("--forecaster", default=None, help="frozen forecaster (default: shipped)")
    s.add_argument("--episodes", type=int, default=None, help="train-split throws recorded")
    s.add_argument("--val-episodes", dest="val_episodes", type=int, default=None)
    s.add_argument("--chunk", type=int, default=None, help="episodes per data file")
    s.add_argument(
        "--record-head",
        dest="record_head",
        default=None,
        help="long head of the ours-long that flies while recording (default none: ballistic)",
    )
    s.add_argument(
        "--record-camera-aim",
        dest="record_camera_aim",
        default=None,
        choices=["forecast", "ballistic"],
        help="where the recording agent's camera looks (with --record-head; ours-long's "
        "--camera-aim)",
    )
    s.add_argument(
        "--extra-data",
        dest="extra_data",
        default=None,
        help="comma list of other long-head runs whose recordings join the fit",
    )
    s.add_argument("--horizon", type=int, default=None, help="steps corrected (48)")
    s.add_argument("--hidden", type=int, default=None)
    s.add_argument("--iterations", type=int, default=None)
    s.add_argument("--batch-size", dest="batch_size", type=int, default=None)
    s.add_argument("--lr", type=float, default=None)
    s.add_argument("--weight-decay", dest="weight_decay", type=float, default=None)
    s.add_argument("--nll-weight", dest="nll_weight", type=float, default=None)
    s.add_argument(
        "--loss",
        default=None,
        choices=["mse", "l2"],
        help="of the residual: mse (a mean) or l2 (the per-step distance: a median)",
    )
    s.add_argument("--val-every", dest="val_every", type=int, default=None)
    s.add_argument("--seed", type=int, default=None)
    s.add_argument("--no-progress", dest="progress", action="store_false", default=None)
    s.set_defaults(fn=_train, train_fn=_train_long_head)


def _add_model_commands(sub) -> None:
    """``train`` and ``evaluate-forecaster``: the learned models."""
    s = sub.add_parser(
        "train", help="train a model: forecaster (or CPP), sampler, modelfree, long-head"
    )
    tsub = s.add_subparsers(dest="what", required=True)
    _add_train_forecaster(tsub)
    _add_train_sampler(tsub)
    _add_train_modelfree(tsub)
    _add_train_long_head(tsub)
    s = sub.add_parser("evaluate-forecaster", help="forecast errors (L2) and a forecast plot")
    s.add_argument("--run", required=True, help="forecaster run or checkpoint directory")
    s.add_argument("--data", required=True, help="val/test recordings (vreact generate)")
    s.add_argument("--out", default=None)
    s.add_argument("--max-samples", dest="max_samples", type=int, default=None)
    s.set_defaults(fn=_evaluate_forecaster)


def _add_experiment_commands(sub) -> None:
    """``experiment`` and ``report``: every experiment of the paper and the results report."""
    from vreact import experiments
    from vreact.report import results

    experiments.add_parser(sub)
    results.add_parser(sub)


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
    s.add_argument("--out", default=None, help="directory for calibration.json (resumable)")
    s.add_argument("--workers", type=int, default=1, help="parallel throws (1: in-process)")
    _add_backend(s)
    s.set_defaults(fn=_calibrate)
    s = sub.add_parser(
        "demo",
        help="ours-full, ours-uniform, cpp-kf, the oracle and the long-horizon agents "
        "(ours-long, oracle-long) on a few dozen test throws: "
        "success table + videos of a catch and a miss",
    )
    s.add_argument("--out", default="runs/demo")
    s.add_argument("--throws", type=int, default=24)
    s.add_argument(
        "--agents",
        default="ours-full,ours-uniform,cpp-kf,oracle,ours-long,oracle-long",
        help="comma-separated agent names (the long-horizon agents use their own N and H)",
    )
    s.add_argument("--n-samples", dest="n_samples", type=int, default=1000)
    s.add_argument("--seed", type=int, default=0)
    s.add_argument("--image-size", dest="image_size", type=int, default=64)
    s.set_defaults(fn=_demo)
    s = sub.add_parser("evaluate", help="evaluate an agent on K throws x R repeats (resumable)")
    s.add_argument("--agent", required=True, help="oracle, still, random, ...")
    s.add_argument("--split", default="test", choices=["val", "test"])
    s.add_argument("--episodes", type=int, default=100, help="K throws (the same every repeat)")
    s.add_argument(
        "--n-samples",
        dest="n_samples",
        type=int,
        default=None,
        help="N (default: the agent's, 1000)",
    )
    s.add_argument("--horizon", type=int, default=None, help="H (default: the agent's, 3)")
    s.add_argument(
        "--iterations",
        type=int,
        default=None,
        help="CEM iterations of the long-horizon agents (oracle-long, ours-long)",
    )
    s.add_argument(
        "--time-weight",
        dest="time_weight",
        type=float,
        default=None,
        help="long-horizon agents: cost per second until the catch (prefers early catches)",
    )
    s.add_argument(
        "--fit-window",
        dest="fit_window",
        type=int,
        default=None,
        help="ours-long: past position estimates in its ballistic fit (0: none)",
    )
    s.add_argument(
        "--long-head",
        dest="long_head",
        default=None,
        help="ours-long: learned correction to its rollout (a `vreact train long-head` run; "
        "default: the shipped one; none: the ballistic rollout)",
    )
    s.add_argument(
        "--uncertainty-weight",
        dest="uncertainty_weight",
        type=float,
        default=None,
        help="long-horizon agents: cost per m of the forecast's predicted std (ours-long with "
        "a long head)",
    )
    s.add_argument(
        "--camera-aim",
        dest="camera_aim",
        default=None,
        choices=["forecast", "ballistic"],
        help="ours-long with a long head: the camera looks at its corrected forecast or at "
        "the ballistic rollout",
    )
    s.add_argument("--seed", type=int, default=0)
    s.add_argument("--repeats", type=int, default=1, help="R runs over the same K throws")
    s.add_argument("--workers", type=int, default=1, help="parallel episodes (1: in-process)")
    s.add_argument("--out", required=True, help="run directory (resumed if it exists)")
    _add_backend(s)
    s.add_argument("--mobility", type=float, default=1.0)
    s.add_argument("--movement-noise", dest="movement_noise", type=float, default=0.0)
    s.add_argument(
        "--camera-mode", dest="camera_mode", default="agent", choices=["agent", "fixed", "oracle"]
    )
    s.add_argument("--image-size", dest="image_size", type=int, default=64)
    s.add_argument("--categories", default=None, help="comma list, or seen / unseen")
    s.add_argument(
        "--cost",
        default=None,
        choices=["l1", "l2", "catch", "min", "sum", "terminal"],
        help="l1 (default) / l2: the paper's MPC; catch (their default) / min / sum / "
        "terminal: the long-horizon agents",
    )
    s.add_argument("--sampler", default="uniform", choices=["uniform", "discrete"])
    s.add_argument("--device", default="cpu", help="planner device (cpu, cuda)")
    s.add_argument(
        "--forecaster",
        default=None,
        help="forecaster run directory (learned agents; default: checkpoints/)",
    )
    s.add_argument(
        "--sampler-run",
        dest="sampler_run",
        default=None,
        help="learned action sampler run directory (ours-full; default: checkpoints/)",
    )
    s.add_argument(
        "--policy-samples",
        dest="policy_samples",
        type=int,
        default=None,
        help="ours-full: at most this many of the N sequences from the policy, the rest "
        "uniform (default: the N it was trained with; 0: all N, as the paper's release)",
    )
    s.add_argument(
        "--model",
        default=None,
        help="model-free policy run directory (modelfree; default: checkpoints/)",
    )
    s.add_argument("--no-progress", dest="progress", action="store_false")
    s.set_defaults(fn=_evaluate)
    s = sub.add_parser("table", help="markdown results table (method x N) from run directories")
    s.add_argument("dirs", nargs="+", metavar="DIR")
    s.set_defaults(fn=_table)
    _add_data_commands(sub)
    _add_export_command(sub)
    _add_model_commands(sub)
    _add_experiment_commands(sub)
    return p


def _os_error_message(e: OSError) -> str:
    """An OSError on a user's path, as one line naming the path."""
    what = e.strerror or str(e)
    if e.filename2 is not None:
        return f"{e.filename} -> {e.filename2}: {what}; check the paths"
    return f"{e.filename}: {what}; check the path (it must exist, or be a writable location)"


def main(argv: list[str] | None = None) -> int:
    """Run one subcommand. User errors (:class:`vreact.errors.UsageError`, any
    ``ValueError``, a missing extra, and an ``OSError`` on a named path) print one line,
    ``vreact CMD: error: ...``, and return 2; anything else is a bug and keeps its
    traceback."""
    from vreact.extras import extras_required

    args = build_parser().parse_args(argv)
    command = args.command if getattr(args, "what", None) is None else f"train {args.what}"
    try:
        with extras_required(f"vreact {args.command}"):
            args.fn(args)
    except (ValueError, FileNotFoundError) as e:
        print(f"vreact {command}: error: {e}", file=sys.stderr)
        return 2
    except OSError as e:
        if e.filename is None:
            raise
        print(f"vreact {command}: error: {_os_error_message(e)}", file=sys.stderr)
        return 2
    return 0


if __name__ == "__main__":
    sys.exit(main())
