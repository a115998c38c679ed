"""The behavior policies of :mod:`vreact.data.mix` (the modes and their mix are documented
there, and in ``vreact generate --help``)."""

from __future__ import annotations

from dataclasses import asdict

import numpy as np

from vreact.agents import make_agent
from vreact.agents.options import ForecasterOptions
from vreact.agents.registry import shared_config
from vreact.config import EnvConfig
from vreact.data.mix import MODES, POLICIES, MixConfig, check_policy
from vreact.plan.camera import active_camera_action
from vreact.plan.dynamics import DeadReckoning
from vreact.world.drone import PITCH_SCALE, YAW_SCALE

__all__ = ["MODES", "POLICIES", "BehaviorPolicy", "MixConfig", "check_policy"]


class BehaviorPolicy:
    """``reset(obs, info, seed) -> mode``, then ``act(obs, dr) -> action`` per step, where
    ``dr`` is the recorder's dead-reckoned drone state (integrated from the commands)."""

    def __init__(
        self,
        policy: str,
        agent_config: ForecasterOptions | None = None,
        env_config: EnvConfig | None = None,
        mix: MixConfig | None = None,
        loaded: dict | None = None,
    ):
        """``loaded``: shared with other policies' ``make_agent`` calls, so their agents
        share one set of networks (``vreact.agents.make_agent``)."""
        self.policy = check_policy(policy)
        self.mix = mix or MixConfig()
        agent_config = agent_config or ForecasterOptions()
        env_config = env_config or EnvConfig()
        self.oracle = (
            make_agent("oracle", shared_config("oracle", **asdict(agent_config)), env_config)
            if policy in ("oracle", "mixed")
            else None
        )
        self.random = (
            make_agent("random", shared_config("random", **asdict(agent_config)), env_config)
            if policy == "random"
            else None
        )
        # "learner" (DAgger-style data): fly the learned ours-uniform agent (the shipped or
        # the given forecaster) so the recordings cover the views it produces itself
        self.learner = (
            make_agent(
                "ours-uniform",
                shared_config("ours-uniform", **asdict(agent_config)),
                env_config,
                loaded=loaded,
            )
            if policy == "learner"
            else None
        )
        self.mode: str | None = None
        self._rng = np.random.default_rng(0)
        self._noise: np.ndarray | None = None

    def _draw_mode(self, rng: np.random.Generator) -> str:
        if self.policy != "mixed":
            return self.policy
        m = self.mix
        u = rng.uniform()
        if u < m.p_oracle_noisy:
            return "oracle_noisy"
        if u < m.p_oracle_noisy + m.p_oracle:
            return "oracle"
        return "still_tracking"

    def reset(self, obs: dict, info: dict, seed: int) -> str:
        rng = np.random.default_rng(seed)
        self.mode = self._draw_mode(rng)
        agent_seed = int(rng.integers(2**31))
        if self.oracle is not None:
            self.oracle.reset(obs, info, seed=agent_seed)
        if self.random is not None:
            self.random.reset(obs, info, seed=agent_seed)
        if self.learner is not None:
            self.learner.reset(obs, info, seed=agent_seed)
        self._rng = rng
        self._noise = None
        self._offset = None
        return self.mode

    def _camera_offset(self, a: np.ndarray) -> np.ndarray:
        """Turn the camera of normalized action ``a`` by the AR(1) angular offset."""
        std = np.radians(self.mix.camera_offset_deg)
        if std == 0:
            return a
        rho = self.mix.noise_correlation
        e = self._rng.standard_normal(2)
        self._offset = e if self._offset is None else rho * self._offset + np.sqrt(1 - rho**2) * e
        pitch = float(a[3]) * PITCH_SCALE
        d_pitch, d_angle = self._offset * std
        a = a.copy()
        a[3] = np.clip((pitch + d_pitch) / PITCH_SCALE, -1.0, 1.0)
        a[4] = a[4] + d_angle / max(np.cos(pitch), 0.2) / YAW_SCALE
        a[4] = (a[4] + 1.0) % 2.0 - 1.0  # yaw wraps around
        return a

    def _ar_noise(self, scale: np.ndarray) -> np.ndarray:
        rho = self.mix.noise_correlation
        e = self._rng.standard_normal(5)
        if self._noise is None:  # first step: draw from the stationary distribution
            self._noise = e
        else:
            self._noise = rho * self._noise + np.sqrt(1 - rho**2) * e
        return self._noise * scale

    def act(
        self, obs: dict, dr: DeadReckoning, learner_action: np.ndarray | None = None
    ) -> np.ndarray:
        """``learner_action``: the learner's action for ``obs`` computed already (in a
        lockstep batch of learners: ``vreact.data.recorder.BatchRecorder``)."""
        mode = self.mode
        if mode is None:
            raise RuntimeError("call reset() before act()")
        if mode == "still":
            a = np.zeros(5)
        elif mode == "random":
            a = np.asarray(self.random.act(obs), dtype=np.float64)
        elif mode == "learner":
            if learner_action is None:
                learner_action = self.learner.act(obs)
            a = np.asarray(learner_action, dtype=np.float64)
        elif mode == "still_tracking":
            o = self.oracle
            fc = o.forecast(obs)
            o.step_index += 1
            next_pos, _ = o.model.step(dr.pos, dr.vel, np.zeros(3))
            cam = active_camera_action(fc[0], next_pos)
            s = self.mix.still_camera_noise
            a = np.concatenate([np.zeros(3), cam]) + self._ar_noise(np.array([0, 0, 0, s, s]))
            a[:3] = 0.0
            a = self._camera_offset(a)
        else:  # oracle, oracle_noisy: plan from the recorded dead-reckoned state
            o = self.oracle
            o.dr.pos, o.dr.vel, o.dr.acc = dr.pos.copy(), dr.vel.copy(), dr.acc.copy()
            a = np.asarray(o.act(obs), dtype=np.float64)
            if mode == "oracle_noisy":
                m = self.mix
                scale = np.array([m.action_noise] * 3 + [m.camera_noise] * 2)
                a = a + self._ar_noise(scale)
            a = self._camera_offset(a)
        return np.clip(a, -1.0, 1.0).astype(np.float32)

    def close(self) -> None:
        for agent in (self.oracle, self.random, self.learner):
            if agent is not None:
                agent.close()
