"""The experiments of the paper, as data: each experiment is one :class:`Experiment` entry
of :data:`EXPERIMENTS` (its methods, the setting it varies, what the report reads from each
cell and how it lays it out). A new experiment is one new entry; the cells, the runner, the
report's numbers and its section all follow from it."""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass, field
from typing import Any

N_VALUES = (10, 100, 1000, 10000, 100000)


class _NoN:
    """The methods without an action sampler (their agent's config has no N): one cell,
    whatever the N axis (``method in NO_N_METHODS``; read from the registry)."""

    def __contains__(self, method) -> bool:
        from vreact.agents import registry
        from vreact.agents.interface import is_external

        if method in registry.names():
            return "n_samples" not in registry.get(method).options
        return isinstance(method, str) and is_external(method)  # AgentOptions: no N

    def __iter__(self):
        from vreact.agents import registry

        return iter(m for m in registry.names() if m in self)


NO_N_METHODS = _NoN()
RETRAINABLE_METHODS = ("ours-uniform", "ours-full")


class _FromRegistry(Mapping):
    """A read-only {method: value} of the registered agents (read at each access, so an
    agent registered later is in it) and the experiments' methods that are not agents."""

    def __init__(self, read, extra: dict):
        self._read, self._extra = read, extra

    def _all(self) -> dict:
        return {**self._read(), **self._extra}

    def __getitem__(self, key):
        return self._all()[key]

    def __iter__(self):
        return iter(self._all())

    def __len__(self) -> int:
        return len(self._all())


def _labels() -> dict:
    from vreact.agents import registry

    return registry.labels()


def _roles() -> dict:
    from vreact.agents import registry

    return registry.roles()


# The label of each method in tables and plots, and the model runs (roles) each evaluates:
# the agents' own (their registration, vreact.agents.zoo), and the forecast experiment's
# "ours", which is a forecaster, not an agent.
METHOD_LABELS: Mapping[str, str] = _FromRegistry(_labels, {"ours": "Ours (forecaster)"})
METHOD_ROLES: Mapping[str, tuple[str, ...]] = _FromRegistry(_roles, {"ours": ("forecaster",)})
# The agents beyond the paper (vreact.agents.long): their cells take the val-chosen planner
# settings (LONG_DEFAULTS), not the paper's H = 3 and the preset's N.
LONG_METHODS = ("oracle-long", "ours-long")
CAMERA_LABELS = {"oracle": "GT", "agent": "estimated", "fixed": "fixed"}

# Evaluate defaults of a cell (what an axis changes).
BASE = {"horizon": 3, "camera_mode": "agent", "mobility": 1.0, "movement_noise": 0.0}
# The evaluate key an experiment varies -> its name in a cell's ``axes`` (and the report).
AXIS_COLUMNS = {
    "n_samples": "n",
    "horizon": "horizon",
    "mobility": "mobility",
    "movement_noise": "noise",
    "camera_mode": "camera",
    "categories": "categories",
    "latency_ms": "latency_ms",
    "camera_hz": "camera_hz",
}
# The sensor's timing (vreact.task.sensing): a cell sets it only away from the default, so
# the default's cell is the one the other experiments run (a shared cell, one name).
SENSING_DEFAULTS = {"latency_ms": 0.0, "camera_hz": 50.0}
# The first test draw a fresh one is not: seed 0's seeded draw (every other cell's throws).
# FRESH_SEED was never used on the test split before its experiment (results/test_looks.jsonl).
FRESH_SEED = 20261222
FRESH_DRAW = {"draw": "balanced", "seed": FRESH_SEED, "episodes": 1000}
# How the report lays a section out (vreact.report.sections.SECTIONS has one per layout).
LAYOUTS = ("by_n", "axis", "per_category", "per_difficulty", "forecast", "beyond")


@dataclass(frozen=True)
class Plot:
    """The report's success-vs-axis plot of an experiment."""

    xlabel: str
    alt: str  # the image's alt text
    logx: bool = False


@dataclass(frozen=True)
class Experiment:
    """One experiment of the paper. ``axis``: the evaluate key it varies (None: none);
    ``readout``: what the report reads per cell; ``repeats``: per preset; ``layout``: how
    the report lays it out (one of :data:`LAYOUTS`), with ``labels`` (a column label per
    value), ``plot`` (None: no plot) and ``shipped_caveat`` (said when it ran on the shipped
    models, not retrained ones); ``timing``: the methods whose decision time it also measures
    (one ``decision-time`` cell each, :mod:`vreact.eval.timing`)."""

    name: str
    title: str
    methods: tuple[str, ...]
    axis: str | None = None
    values: tuple = ()
    readout: str = "success"  # success | per_category | per_difficulty | forecast
    repeats: dict = field(default_factory=lambda: {"cpu": 1, "paper": 1})
    retrain: bool = False  # --retrain allowed
    paper: str = ""  # where the paper's numbers are (docs/paper.md)
    layout: str = "axis"
    labels: tuple[str, ...] = ()
    plot: Plot | None = None
    shipped_caveat: str = ""
    timing: tuple[str, ...] = ()  # methods whose decision time it measures (decision-time cells)
    fixed: dict = field(default_factory=dict)  # evaluate settings of all its cells (a draw)

    @property
    def column(self) -> str | None:
        """The name of the varied setting in a cell's ``axes`` (None: no axis)."""
        return AXIS_COLUMNS[self.axis] if self.axis else None


EXPERIMENTS: dict[str, Experiment] = {
    e.name: e
    for e in (
        Experiment(
            "main",
            "Success vs number of sampled action sequences N (H = 3)",
            (
                "cpp",
                "cpp-kf",
                "cpp-kf-ballistic",
                "modelfree",
                "me-uniform",
                "ours-uniform",
                "ours-full",
                "oracle",
            ),
            axis="n_samples",
            values=N_VALUES,
            repeats={"cpu": 3, "paper": 3},
            paper="docs/paper.md, Main table",
            layout="by_n",
            plot=Plot("N (log)", "success vs N", logx=True),
        ),
        Experiment(
            "category",
            "Per-category success",
            ("ours-uniform", "ours-full"),
            readout="per_category",
            paper="docs/paper.md, Other tables (per category)",
            layout="per_category",
        ),
        Experiment(
            "difficulty",
            "Success by difficulty (collisions before the catch)",
            ("ours-uniform", "ours-full"),
            readout="per_difficulty",
            paper="docs/paper.md, Other tables (difficulty)",
            layout="per_difficulty",
        ),
        Experiment(
            "mobility",
            "Success vs mobility (share of the maximum acceleration)",
            ("ours-uniform", "ours-full"),
            axis="mobility",
            values=(1.0, 0.8, 0.6, 0.4, 0.2),
            retrain=True,
            paper="docs/paper.md, Other tables (mobility)",
            labels=("100%", "80%", "60%", "40%", "20%"),
            plot=Plot("mobility (share of max acceleration)", "success vs mobility"),
        ),
        Experiment(
            "noise",
            "Success vs movement noise (std of the Gaussian drone displacement, m)",
            ("ours-uniform", "ours-full"),
            axis="movement_noise",
            values=(0.0, 0.01, 0.05, 0.1, 0.15),
            retrain=True,
            paper="docs/paper.md, Claims without numbers (a figure)",
            labels=("0", "0.01", "0.05", "0.1", "0.15"),
            plot=Plot("movement noise std (m)", "success vs noise"),
        ),
        Experiment(
            "unseen",
            "Unseen categories (train on 15, test on the 5 others)",
            ("ours-uniform", "ours-full"),
            axis="categories",
            values=("seen", "unseen"),
            repeats={"cpu": 1, "paper": 3},
            retrain=True,
            paper="docs/paper.md, Other tables (unseen categories)",
            labels=("seen categories", "unseen categories"),
            shipped_caveat="Shipped models: they were trained on all 20 categories, so the "
            "'unseen' ones were seen in training; run with --retrain for the paper's protocol.",
        ),
        Experiment(
            "camera",
            "Camera: ground-truth angles (GT), estimated (active), fixed",
            ("ours-uniform", "ours-full"),
            axis="camera_mode",
            values=("oracle", "agent", "fixed"),
            paper="docs/paper.md, Other tables (camera)",
            labels=tuple(CAMERA_LABELS[v] for v in ("oracle", "agent", "fixed")),
        ),
        Experiment(
            "horizon",
            "Success vs planning horizon H",
            ("ours-uniform",),
            axis="horizon",
            values=(1, 2, 3, 4, 5, 6),
            paper="the paper's horizon figure (longer than H = 3 did worse)",
            labels=tuple(f"H={h}" for h in (1, 2, 3, 4, 5, 6)),
            plot=Plot("horizon H", "success vs horizon"),
        ),
        Experiment(
            "forecast-error",
            "Forecast errors (L2) of position, velocity, acceleration: ours vs CPP",
            ("ours", "cpp"),
            readout="forecast",
            paper="docs/paper.md, Forecast error",
            layout="forecast",
        ),
        Experiment(
            "beyond",
            "Beyond the paper: planning to the catch, beside the paper's H = 3 agents",
            ("oracle", "ours-full", "oracle-long", "ours-long"),
            paper="not in the paper (issue 18; docs/models.md, Long-horizon planning)",
            layout="beyond",
            timing=("oracle", "ours-full", "oracle-long", "ours-long"),
        ),
        Experiment(
            "beyond-horizon",
            "Beyond the paper: success vs planning horizon H of the agents that plan to the catch",
            LONG_METHODS,
            axis="horizon",
            values=(3, 6, 10, 20, 48),
            paper="not in the paper (its horizon figure: longer than H = 3 did worse)",
            labels=tuple(f"H={h}" for h in (3, 6, 10, 20, 48)),
            plot=Plot("horizon H (control steps)", "success vs horizon, long agents"),
        ),
        Experiment(
            "beyond-n",
            "Beyond the paper: success vs sequences per CEM iteration N of the agents that "
            "plan to the catch",
            LONG_METHODS,
            axis="n_samples",
            values=(16, 64, 256, 1024),
            paper="not in the paper",
            labels=tuple(f"N={n}" for n in (16, 64, 256, 1024)),
            plot=Plot("N per CEM iteration (log)", "success vs N, long agents", logx=True),
        ),
        Experiment(
            "beyond-fresh",
            "Beyond the paper: the agents that plan to the catch on a fresh, "
            "category-balanced test draw (50 throws per category)",
            LONG_METHODS,
            paper="not in the paper (issue 30: a fresh draw for what was tuned while looking)",
            layout="beyond",
            fixed=FRESH_DRAW,
        ),
        Experiment(
            "beyond-latency",
            "Beyond the paper: success vs perception-to-action latency (the decision at "
            "step t sees the frames of step t - latency)",
            LONG_METHODS,
            axis="latency_ms",
            values=(0.0, 20.0, 40.0, 80.0),
            paper="not in the paper (issue 32: a real camera and computer)",
            labels=("0 ms", "20 ms", "40 ms", "80 ms"),
            plot=Plot("latency (ms)", "success vs latency, long agents"),
        ),
        Experiment(
            "beyond-camera-rate",
            "Beyond the paper: success vs camera frame rate (a frame every 1, 2 or 4 "
            "control steps)",
            LONG_METHODS,
            axis="camera_hz",
            values=(50.0, 25.0, 12.5),
            paper="not in the paper (issue 32: a real camera and computer)",
            labels=("50 Hz", "25 Hz", "12.5 Hz"),
            plot=Plot("camera frame rate (Hz)", "success vs camera rate, long agents"),
        ),
    )
}
EXPERIMENT_NAMES = tuple(EXPERIMENTS)


def fmt_value(v: Any) -> str:
    """A setting as it appears in cell and model directory names (floats as ``%g``)."""
    return f"{v:g}" if isinstance(v, float) else str(v)
