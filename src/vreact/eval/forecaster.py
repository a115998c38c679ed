"""``vreact evaluate-forecaster``: L2 errors of the estimated object position, velocity and
acceleration on recorded val/test episodes (the paper's appendix table), and a plot of
forecast vs true trajectories for a few throws (the paper's forecast figure).

Units: position m, velocity m/s, acceleration m/s^2, in the drone-start frame, for the
window's latest frame. Besides the means (``errors.json``), every window's errors go to
``window_errors.csv.gz`` (episode, t, one column per head), so that two forecasters
measured on the same recordings can be compared window by window
(:mod:`vreact.eval.forecast_pairs`)."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import torch
from torch.utils.data import DataLoader
from tqdm import tqdm

from vreact.errors import UsageError
from vreact.eval.configs import EvaluateForecasterConfig
from vreact.forecast.checkpoint import load_forecaster

HEADS = {"position": "object_pos", "velocity": "object_vel", "acceleration": "object_acc"}


@torch.no_grad()
def forecast_errors(
    run: str | Path,
    data: str | Path,
    max_samples: int | None = None,
    batch_size: int = 128,
    progress: bool = True,
) -> dict:
    """Mean L2 error of each head over the windows of ``data``."""
    from vreact.data.dataset import ThrowWindows

    net = load_forecaster(run)
    ds = ThrowWindows(data, verify=True)
    ds.check_image_size(net.cfg.image_size, f"the forecaster {run}")
    if len(ds) == 0:
        from vreact.errors import UsageError

        raise UsageError(
            f"{data} holds no episode windows to measure errors on; record some with "
            "`vreact generate --episodes N --out DIR`"
        )
    n = len(ds) if max_samples is None else min(len(ds), int(max_samples))
    idx = np.linspace(0, len(ds) - 1, n).astype(int).tolist()
    loader = DataLoader(torch.utils.data.Subset(ds, idx), batch_size=batch_size)
    sums = {h: 0.0 for h in net.cfg.heads}
    per: dict[str, list[np.ndarray]] = {h: [] for h in net.cfg.heads}
    for batch in tqdm(loader, disable=not progress, desc="forecast errors", unit="batch"):
        out = net(batch["frames"], batch["drone_state"].float())
        for h in net.cfg.heads:
            err = torch.linalg.vector_norm(out[h] - batch[HEADS[h]].float(), dim=1)
            sums[h] += float(err.sum())
            per[h].append(err.double().numpy())
    where = [ds.locate(i) for i in idx]
    windows = {
        "episode": np.array([e for _, e, _ in where], dtype=np.int64),
        "t": np.array([t for _, _, t in where], dtype=np.int64),
        **{f"l2_{h}": np.concatenate(v) for h, v in per.items()},
    }
    return {"samples": n, **{f"l2_{h}": v / n for h, v in sums.items()}, "windows": windows}


WINDOWS_FILE = "window_errors.csv.gz"


def write_windows(path: Path, windows: dict[str, np.ndarray]) -> Path:
    """The per-window errors as a gzipped CSV (episode, t, l2_<head>...; errors to 1e-6 m,
    written without a timestamp: the same errors give the same bytes)."""
    import gzip
    import io

    cols = list(windows)
    buf = io.StringIO()
    buf.write(",".join(cols) + "\n")
    for i in range(len(windows["episode"])):
        vals = [str(int(windows[c][i])) if c in ("episode", "t") else f"{windows[c][i]:.6f}"
                for c in cols]  # fmt: skip
        buf.write(",".join(vals) + "\n")
    with open(path, "wb") as raw, gzip.GzipFile(fileobj=raw, mode="wb", mtime=0) as f:
        f.write(buf.getvalue().encode())
    return path


@torch.no_grad()
def plot_forecasts(
    run: str | Path, data: str | Path, out_png: str | Path, episodes: int = 4, horizon: int = 10
) -> Path:
    """3D plot: true object trajectory and, every 5 steps, the H-step NME forecast."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from vreact.data.dataset import ThrowWindows

    net = load_forecaster(run)
    ds = ThrowWindows(data, horizon=horizon)
    rows = np.asarray(ds._row)
    fig = plt.figure(figsize=(4 * episodes, 4))
    for j, r in enumerate(np.unique(rows)[:episodes]):
        ax = fig.add_subplot(1, episodes, j + 1, projection="3d")
        samples = np.flatnonzero(rows == r)
        truth = np.stack([ds[int(i)]["object_pos"].numpy() for i in samples])
        ax.plot(truth[:, 0], truth[:, 1], truth[:, 2], "k-", label="true")
        for i in samples[::5]:
            s = ds[int(i)]
            f = net.forecast(s["frames"][None], s["drone_state"][None].float(), horizon)["future"][
                0
            ].numpy()
            ax.plot(f[:, 0], f[:, 1], f[:, 2], "r-", alpha=0.8)
        ax.set_title(f"episode {int(r)}")
        ax.set_xlabel("x (m)")
        ax.set_ylabel("y (m)")
        ax.set_zlabel("z (m)")
    fig.tight_layout()
    out_png = Path(out_png)
    out_png.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(out_png, dpi=80)
    plt.close(fig)
    return out_png


def main(cfg: dict | EvaluateForecasterConfig) -> dict:
    """``vreact evaluate-forecaster``; ``cfg`` an
    :class:`~vreact.eval.configs.EvaluateForecasterConfig` or a dict of its fields: run,
    data, out (dir for errors.json and forecast.png), max_samples, plot_episodes."""
    from vreact.configs import check_keys, field_names, settings

    cfg = settings(cfg)
    check_keys(cfg, field_names(EvaluateForecasterConfig), "evaluate-forecaster")
    run, data = cfg.get("run"), cfg.get("data")
    if not data or not Path(data).exists():
        raise FileNotFoundError(
            f"no recordings at {data!r}; record some with "
            "`vreact generate --split test --episodes 200 --out DIR`"
        )
    from vreact import checks

    if cfg.get("max_samples") is not None:
        checks.count(cfg["max_samples"], "--max-samples", 1)
    if not run:
        raise UsageError("evaluate-forecaster needs --run (a forecaster run directory)")
    checks.in_dir(run, "--run", "train one with `vreact train forecaster`")
    checks.in_dir(data, "--data", "record one with `vreact generate --out DIR`")
    if not cfg.get("out") and _shipped(run):
        raise UsageError(
            f"--run {run} is a shipped checkpoint, which is never written into; "
            "pass --out DIR for errors.json and forecast.png"
        )
    if cfg.get("out") and _shipped(cfg["out"]):
        raise UsageError(
            f"--out {cfg['out']} lies in the shipped checkpoints, which are never written "
            "into; pick a folder outside them"
        )
    out = checks.out_dir(cfg.get("out") or Path(run) / "forecast_eval", create=False)
    res = forecast_errors(run, data, cfg.get("max_samples"))
    out.mkdir(parents=True, exist_ok=True)
    write_windows(out / WINDOWS_FILE, res.pop("windows"))
    res["windows"] = WINDOWS_FILE
    res["plot"] = str(
        plot_forecasts(run, data, out / "forecast.png", int(cfg.get("plot_episodes", 4)))
    )
    (out / "errors.json").write_text(json.dumps(res, indent=2))
    print(json.dumps(res))
    return res


def _shipped(run: str | Path) -> bool:
    """Whether ``run`` lies in the shipped checkpoints (the repository's or the wheel's)."""
    from vreact.agents import CHECKPOINTS

    return Path(run).resolve().is_relative_to(CHECKPOINTS.resolve())
