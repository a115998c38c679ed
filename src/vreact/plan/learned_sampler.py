"""The learned action sampler (the paper's Fig. 2b): a Gaussian policy the MPC samples from.

The policy network reads the forecast object trajectory relative to the drone (H x 3, m),
the drone's estimated velocity (m/s) and acceleration (m/s^2), and the forecaster's
visual representation r_t (256); it gives a Gaussian per action dimension (the three
acceleration components, normalized to [-1, 1] by the drone's maximum acceleration): mean
``tanh(mu)``, std ``softplus(s) + std_floor``; and a value estimate (the critic).

As a sampler, it draws N sequences of H accelerations: each step i.i.d. from the Gaussian,
except a share ``uniform_share`` of the sequences drawn uniformly over the action box
(exploration, and a safety net when the policy is confidently wrong: with many samples
the planner is never much worse than the uniform one), and sequence 0, which is the mean
repeated (the policy's own best guess is always a candidate). The MPC picks the cheapest;
:meth:`SamplerPolicy.log_prob` gives the mixture's log-density of the executed action for
the actor-critic update.

``policy_samples`` caps how many of the N sequences come from the policy (the rest are
uniform). The policy learns to propose candidates for an argmin over the N it is trained
with; asked for many more, the argmin over its concentrated proposals becomes an exact
minimizer of the H-step cost, which saturates the controls (bang-bang) and catches less
than the same cost minimized loosely (docs/models.md, "At large N"). Capped at the training
N, a larger N only adds uniform candidates, so the planner never gets worse with N than
the policy at its training N or the uniform sampler at N.
"""

from __future__ import annotations

import hashlib
import math
from dataclasses import asdict, dataclass

import torch
from torch import nn
from torch.nn import functional as F

from vreact.plan.samplers import ActionSampler, PlanContext

FEATURE_SIZE = 256  # r_t
POSITION_SCALE = 1.0  # m
VELOCITY_SCALE = 4.0  # m/s
ACCELERATION_SCALE = 25.0  # m/s^2


@dataclass(frozen=True)
class SamplerConfig:
    """Shape of the policy and the sampler's mixture; stored with the checkpoint.

    ``horizon`` (H) of the forecast it reads; ``max_acceleration`` (m/s^2) the action
    limits it was trained under; ``forecaster_id``: fingerprint of the frozen forecaster
    whose r_t it reads (a sampler does not work with another forecaster's features)."""

    horizon: int = 3
    max_acceleration: float = 25.0
    hidden: int = 256
    std_floor: float = 0.05  # normalized action units
    uniform_share: float = 0.1
    forecaster_id: str = ""

    def __post_init__(self) -> None:
        if isinstance(self.horizon, bool) or not isinstance(self.horizon, int) or self.horizon < 1:
            raise ValueError(f"horizon must be an integer >= 1, got {self.horizon!r}")
        if not self.max_acceleration > 0:
            raise ValueError(f"max_acceleration must be > 0 m/s^2, got {self.max_acceleration!r}")
        if not 0 < self.std_floor < 1:
            raise ValueError(f"std_floor must be in (0, 1), got {self.std_floor!r}")
        if not 0 <= self.uniform_share < 1:
            raise ValueError(f"uniform_share must be in [0, 1), got {self.uniform_share!r}")

    def to_dict(self) -> dict:
        return asdict(self)

    @classmethod
    def from_dict(cls, d: dict) -> SamplerConfig:
        known = set(cls.__dataclass_fields__)
        return cls(**{k: v for k, v in d.items() if k in known})


def forecaster_fingerprint(net: nn.Module) -> str:
    """A short hash of a forecaster's weights (what a sampler checkpoint was trained with);
    an inference form (:func:`vreact.forecast.inference.inference_form`) gives the hash of
    the weights it was made from."""
    given = getattr(net, "weights_fingerprint", None)
    if given is not None:
        return given
    h = hashlib.sha256()
    for name, t in sorted(net.state_dict().items()):
        h.update(name.encode())
        h.update(t.detach().cpu().contiguous().numpy().tobytes())
    return h.hexdigest()[:16]


def policy_inputs(
    forecast: torch.Tensor,
    drone_position: torch.Tensor,
    drone_velocity: torch.Tensor,
    drone_acceleration: torch.Tensor,
) -> torch.Tensor:
    """The policy's non-visual input, ``(..., 3H + 6)``: forecast relative to the drone
    (m), drone velocity and acceleration, each scaled to order 1."""
    rel = (forecast - drone_position[..., None, :]) / POSITION_SCALE
    return torch.cat(
        [
            rel.flatten(-2),
            drone_velocity / VELOCITY_SCALE,
            drone_acceleration / ACCELERATION_SCALE,
        ],
        dim=-1,
    )


class SamplerPolicy(nn.Module):
    """Actor-critic network: (policy inputs, r_t) -> Gaussian (mean, std) and value."""

    def __init__(self, cfg: SamplerConfig):
        super().__init__()
        self.cfg = cfg
        h = cfg.hidden
        self.state_mlp = nn.Sequential(
            nn.Linear(3 * cfg.horizon + 6, 128), nn.ReLU(), nn.Linear(128, 128), nn.ReLU()
        )
        self.feature_mlp = nn.Sequential(nn.Linear(FEATURE_SIZE, 128), nn.ReLU())
        self.trunk = nn.Sequential(nn.Linear(256, h), nn.ReLU(), nn.Linear(h, h), nn.ReLU())
        self.mean = nn.Linear(h, 3)
        self.std = nn.Linear(h, 3)
        self.value = nn.Linear(h, 1)
        with torch.no_grad():  # start wide: std ~ 0.5 of the action range
            self.std.bias.fill_(0.0)
            self.mean.weight.mul_(0.1)
            self.mean.bias.zero_()

    def forward(
        self, inputs: torch.Tensor, features: torch.Tensor
    ) -> tuple[torch.Tensor, torch.Tensor, torch.Tensor]:
        """(mean, std) in normalized action units, ``(B, 3)`` each, and value ``(B,)``."""
        z = self.trunk(torch.cat([self.state_mlp(inputs), self.feature_mlp(features)], dim=-1))
        mean = torch.tanh(self.mean(z))
        std = F.softplus(self.std(z)) + self.cfg.std_floor
        return mean, std, self.value(z).squeeze(-1)

    def log_prob(self, mean: torch.Tensor, std: torch.Tensor, action: torch.Tensor) -> torch.Tensor:
        """Log-density of normalized ``action`` (B, 3) under the sampler's mixture of the
        Gaussian (clipped to the box: boundary mass ignored) and the uniform box."""
        gauss = torch.distributions.Normal(mean, std).log_prob(action).sum(-1)
        u = self.cfg.uniform_share
        if u == 0:
            return gauss
        uniform = torch.full_like(gauss, -3 * math.log(2.0))
        return torch.logaddexp(gauss + math.log(1 - u), uniform + math.log(u))

    @staticmethod
    def entropy(std: torch.Tensor) -> torch.Tensor:
        return torch.distributions.Normal(torch.zeros_like(std), std).entropy().sum(-1)


class LearnedSampler(ActionSampler):
    """An :class:`ActionSampler` drawing from a :class:`SamplerPolicy`.

    Needs ``context.extras``: ``features`` (r_t, (256,)) and ``drone_acceleration`` (3,).
    After each :meth:`sample`, ``last`` holds the policy's inputs and output (what the
    actor-critic update needs)."""

    def __init__(
        self,
        policy: SamplerPolicy,
        seed: int = 0,
        device: str = "cpu",
        policy_samples: int | None = None,
    ):
        super().__init__(policy.cfg.max_acceleration, seed, device)
        if policy_samples is not None and (
            isinstance(policy_samples, bool)
            or not isinstance(policy_samples, int)
            or policy_samples < 1
        ):
            raise ValueError(
                f"policy_samples must be None (all N from the policy) or an integer >= 1, "
                f"got {policy_samples!r}"
            )
        self.policy = policy.to(self.device).eval()
        self.policy_samples = policy_samples  # None: all N sequences from the policy
        self.last: dict | None = None
        self._next: dict | None = None

    def inputs(self, context: PlanContext) -> tuple[torch.Tensor, torch.Tensor]:
        """The policy's input row of ``context``: (policy inputs (3H + 6,), r_t (256,))."""
        ex = context.extras
        if "features" not in ex or "drone_acceleration" not in ex:
            raise ValueError(
                "the learned sampler needs the forecaster's features and the drone's "
                "acceleration in the plan context (extras 'features', 'drone_acceleration')"
            )
        feats = torch.as_tensor(ex["features"], dtype=torch.float32, device=self.device)
        acc = torch.as_tensor(ex["drone_acceleration"], dtype=torch.float32, device=self.device)
        inputs = policy_inputs(
            context.forecast, context.drone_position, context.drone_velocity, acc
        )
        return inputs, feats.reshape(-1)

    def distribution(self, context: PlanContext) -> dict:
        inputs, feats = self.inputs(context)
        with torch.inference_mode():
            out = self.policy(inputs[None], feats[None])
        return distribution_row(inputs, feats, out, 0)

    def prefetch(self, d: dict) -> None:
        """The :meth:`distribution` of the next :meth:`sample`'s context, computed in a
        batch of episodes (agents/batch.py): that sample uses it instead of a forward."""
        self._next = d

    def sample(self, n: int, horizon: int, context: PlanContext) -> torch.Tensor:
        d, self._next = self._next, None
        d = d if d is not None else self.distribution(context)
        self.last = d
        out = torch.empty((horizon, 3, n), device=self.device)
        n_policy = n if self.policy_samples is None else min(n, self.policy_samples)
        n_uniform = int(round(self.policy.cfg.uniform_share * n_policy)) if n_policy > 1 else 0
        n_gauss = n_policy - n_uniform
        n_uniform = n - n_gauss  # the policy's uniform share plus every sequence beyond the cap
        noise = torch.randn((horizon, 3, n_gauss), generator=self.generator, device=self.device)
        out[:, :, :n_gauss] = d["mean"][None, :, None] + d["std"][None, :, None] * noise
        out[:, :, 0] = d["mean"][None, :]  # the mean sequence is always a candidate
        if n_uniform:
            out[:, :, n_gauss:].uniform_(-1.0, 1.0, generator=self.generator)
        return out.clamp_(-1.0, 1.0).mul_(self.max_acceleration)


def distribution_row(inputs: torch.Tensor, feats: torch.Tensor, out: tuple, i: int) -> dict:
    """Row ``i`` of a policy forward ``out`` = (mean, std, value) as a sampler distribution."""
    mean, std, value = out
    return {
        "inputs": inputs,
        "features": feats,
        "mean": mean[i],
        "std": std[i],
        "value": float(value[i]),
    }


def prefetch_distributions(policy: nn.Module, samplers: list, contexts: list) -> None:
    """One forward of ``policy`` (the samplers' policy, or its :func:`batch_exact` view: then
    each row is what the sampler's own forward would give, bit for bit) over the contexts
    of B episodes; each sampler gets its row for its next :meth:`LearnedSampler.sample`."""
    rows = [s.inputs(c) for s, c in zip(samplers, contexts, strict=True)]
    with torch.no_grad():
        out = policy(torch.stack([r[0] for r in rows]), torch.stack([r[1] for r in rows]))
    for i, (s, (inputs, feats)) in enumerate(zip(samplers, rows, strict=True)):
        s.prefetch(distribution_row(inputs, feats, out, i))


SAMPLER_WEIGHTS, SAMPLER_CONFIG = "sampler.safetensors", "sampler.json"


def save_sampler(
    policy: SamplerPolicy, run_dir, name: str = SAMPLER_WEIGHTS, extra: dict | None = None
):
    """Weights as safetensors (written atomically) + config JSON (``sampler.json``)."""
    import json
    from pathlib import Path

    from safetensors.torch import save_file

    run = Path(run_dir)
    run.mkdir(parents=True, exist_ok=True)
    tmp = run / f".{name}.tmp"
    save_file({k: v.detach().cpu().contiguous() for k, v in policy.state_dict().items()}, str(tmp))
    tmp.replace(run / name)
    # the config file describes the best weights (sampler.safetensors); other names (the
    # latest weights of a run, same config) write it only when it is missing, and add
    # their sha256 to it
    from vreact.checks import HASH_KEY, record_hash
    from vreact.jobs import write_json

    old = {}
    if (run / SAMPLER_CONFIG).is_file():
        try:
            old = json.loads((run / SAMPLER_CONFIG).read_text())
        except ValueError:
            old = {}
    if name == SAMPLER_WEIGHTS or not isinstance(old, dict) or "sampler" not in old:
        meta = {"sampler": policy.cfg.to_dict(), **(extra or {})}
        if isinstance(old, dict) and isinstance(old.get(HASH_KEY), dict):
            meta[HASH_KEY] = old[HASH_KEY]
    else:
        meta = old
    write_json(run / SAMPLER_CONFIG, record_hash(meta, run / name))
    return run / name


def trained_n_samples(run_dir) -> int | None:
    """The N a sampler run was trained with (its ``sampler.json``), or None if unrecorded."""
    import json
    from pathlib import Path

    try:
        meta = json.loads((Path(run_dir) / SAMPLER_CONFIG).read_text())
        n = meta["train_config"]["n_samples"]
    except (OSError, json.JSONDecodeError, KeyError, TypeError):
        return None
    return int(n) if isinstance(n, int) and not isinstance(n, bool) and n >= 1 else None


def load_sampler(run_dir, name: str = SAMPLER_WEIGHTS, device: str = "cpu") -> SamplerPolicy:
    """The sampler policy saved in ``run_dir``; clear errors for missing or corrupt files."""
    import json
    from pathlib import Path

    from safetensors import SafetensorError
    from safetensors.torch import load_file

    from vreact.checks import check_finite, check_hash

    run = Path(run_dir)
    if not run.is_dir():
        raise FileNotFoundError(
            f"no sampler run at {run} (not a directory); train one with "
            f"`vreact train sampler --forecaster RUN --out {run}`"
        )
    for p in (run / SAMPLER_CONFIG, run / name):
        if not p.is_file():
            raise FileNotFoundError(
                f"{run} is not a finished sampler run: {p} is missing; pass one, or "
                "train one into a new folder with "
                "`vreact train sampler --forecaster RUN --out NEW_DIR`"
            )
    try:
        meta = json.loads((run / SAMPLER_CONFIG).read_text())
        cfg = SamplerConfig.from_dict(meta["sampler"])
    except (json.JSONDecodeError, KeyError, TypeError, ValueError) as e:
        raise ValueError(f"corrupt sampler config {run / SAMPLER_CONFIG}: {e}") from e
    policy = SamplerPolicy(cfg)
    try:
        state = load_file(str(run / name), device=device)
        check_finite(state, run / name)
        check_hash(run / name, meta, run / SAMPLER_CONFIG)
        policy.load_state_dict(state)
    except (SafetensorError, OSError, RuntimeError) as e:
        raise ValueError(
            f"corrupt or mismatched sampler weights {run / name}: {e}; retrain or restore it"
        ) from e
    return policy.to(device).eval()
