"""Recording episodes for ``vreact generate``: an env, a behavior policy, the arrays.

:class:`EpisodeRecorder` plays one episode per task and returns its arrays and attributes
(``{"attrs": ..., "arrays": ...}``, as ``shards.write_episode`` takes them). With the
``learner`` policy (the learned ours-uniform agent flies) and a batch size B > 1,
:class:`BatchRecorder` plays a chunk of episodes B at a time in lockstep: B envs and B
policies whose learners act through one :class:`vreact.agents.batch.BatchedAgent` (one
row-exact forecaster forward per step), with the same episodes as one at a time.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from vreact.agents.options import AgentOptions
from vreact.config import EnvConfig
from vreact.data import shards
from vreact.data.mix import MixConfig
from vreact.data.policy import BehaviorPolicy
from vreact.jobs import episode_seeds, jsonable
from vreact.plan.dynamics import DeadReckoning, DroneModel
from vreact.task.rules import MAX_STEPS

BATCHED_POLICIES = ("learner",)  # the policies a lockstep batch speeds up (a network acts)


@dataclass(frozen=True)
class GenTask:
    episode: int
    throw: dict
    env_seed: int
    policy_seed: int


def make_tasks(seed: int, episodes: list[int], throws: dict[int, dict]) -> list[GenTask]:
    return [GenTask(k, throws[k], *episode_seeds(seed, 0, k)) for k in episodes]


class _Episode:
    """One episode being recorded: the policy's mode, the dead reckoning, the arrays."""

    def __init__(self, task: GenTask, env, pol: BehaviorPolicy, model: DroneModel, split: str):
        self.task, self.env, self.pol, self.split = task, env, pol, split
        self.obs, info = env.reset(seed=task.env_seed, options={"throw": task.throw})
        self.mode = pol.reset(self.obs, info, seed=task.policy_seed)
        self.dr = DeadReckoning(model)
        self.frames = [self.obs["frames"][3 * i : 3 * i + 3] for i in range(3)]
        self.states: dict[str, list] = {k: [] for k in shards.STATE_ARRAYS if k[:4] == "obs/"}
        self.actions: list = []
        self.rewards: list = []
        self.dones: list = []
        self.info = info
        self._snap(info)

    def _snap(self, info: dict) -> None:
        s, dr = self.states, self.dr
        s["obs/camera"].append([info["camera_pitch"], info["camera_yaw"]])
        s["obs/drone_pos"].append(info["drone_position"])
        s["obs/drone_vel"].append(info["drone_velocity"])
        s["obs/drone_acc"].append(info["drone_acceleration"])
        s["obs/drone_pos_dr"].append(dr.pos.copy())
        s["obs/drone_vel_dr"].append(dr.vel.copy())
        s["obs/drone_acc_dr"].append(dr.acc.copy())
        s["obs/object_pos"].append(info["object_position"])
        s["obs/object_vel"].append(info["object_velocity"])
        s["obs/object_acc"].append(info["object_acceleration"])
        s["obs/object_vel_true"].append(info["object_velocity_true"])
        s["obs/collisions"].append(info["collisions"])
        s["obs/caught"].append(info["caught"])
        s["obs/step"].append(info["step"])

    def step(self, a: np.ndarray) -> bool:
        """Apply action ``a``; True when the episode ended."""
        obs, reward, terminated, truncated, info = self.env.step(a)
        self.dr.update(a[:3].astype(np.float64) * self.env.max_acceleration)
        self.frames.append(obs["frames"][6:9])
        self._snap(info)
        self.actions.append(a)
        self.rewards.append(float(reward))
        self.dones.append(bool(terminated or truncated))
        self.obs, self.info = obs, info
        if not (terminated or truncated) and len(self.actions) >= 10 * MAX_STEPS:
            raise RuntimeError(f"episode {self.task.episode} did not end after {10 * MAX_STEPS}")
        return bool(terminated or truncated)

    def result(self) -> dict:
        arrays = {k: np.asarray(v) for k, v in self.states.items()}
        arrays["obs/frames"] = np.stack(self.frames)
        arrays["actions"] = np.stack(self.actions).astype(np.float32)
        arrays["rewards"] = np.asarray(self.rewards)
        arrays["dones"] = np.asarray(self.dones)
        info, task = self.info, self.task
        throw = info["throw"]
        attrs = {
            "episode": task.episode,
            "throw_id": int(throw["throw_id"]),
            "split": self.split,
            "scene": int(throw["scene"]),
            "category": info["category"],
            "difficulty": info["difficulty"],
            "collisions": int(info["collisions"]),
            "caught": bool(info["caught"]),
            "termination_reason": info["termination_reason"],
            "num_samples": len(self.actions),
            "num_frames": len(self.frames),
            "mode": self.mode,
            "env_seed": task.env_seed,
            "policy_seed": task.policy_seed,
            "throw": jsonable(throw),
        }
        return {"attrs": attrs, "arrays": arrays}


class EpisodeRecorder:
    """One env and one behavior policy; :meth:`run` plays one episode and returns its
    arrays and attributes (``{"attrs": ..., "arrays": ...}``, as ``shards.write_episode``)."""

    def __init__(
        self, policy: str, agent_config: AgentOptions, env_config: EnvConfig, mix: MixConfig
    ):
        from vreact.env import DroneCatchEnv

        self.env = DroneCatchEnv(config=env_config)
        self.policy = BehaviorPolicy(policy, agent_config, env_config, mix)
        self.model = DroneModel.for_mobility(env_config.mobility, agent_config.position_model)
        self.split = env_config.split

    def run(self, task: GenTask) -> dict:
        ep = _Episode(task, self.env, self.policy, self.model, self.split)
        while not ep.step(self.policy.act(ep.obs, ep.dr)):
            pass
        return ep.result()

    record = run

    def close(self) -> None:
        self.policy.close()
        self.env.close()


class BatchRecorder:
    """B envs and B behavior policies (their learners share one network) recording a
    chunk of episodes in lockstep; :meth:`run` returns the chunk's episodes in completion
    order, each as :class:`EpisodeRecorder` records it."""

    def __init__(
        self,
        policy: str,
        agent_config: AgentOptions,
        env_config: EnvConfig,
        mix: MixConfig,
        batch_size: int,
    ):
        from vreact.agents.batch import BatchedAgent
        from vreact.env import DroneCatchEnv

        loaded: dict = {}
        self.policies = [
            BehaviorPolicy(policy, agent_config, env_config, mix, loaded=loaded)
            for _ in range(batch_size)
        ]
        self.envs = [DroneCatchEnv(config=env_config) for _ in range(batch_size)]
        self.learners = BatchedAgent([p.learner for p in self.policies])
        self.model = DroneModel.for_mobility(env_config.mobility, agent_config.position_model)
        self.split = env_config.split

    def run(self, tasks: list[GenTask]) -> list[dict]:
        todo, done = list(reversed(tasks)), []
        slots: dict[int, _Episode] = {}

        def start(i: int) -> None:
            slots[i] = _Episode(todo.pop(), self.envs[i], self.policies[i], self.model, self.split)

        for i in range(min(len(self.envs), len(todo))):
            start(i)
        while slots:
            running = sorted(slots)
            acts = self.learners.act_batch(running, [slots[i].obs for i in running])
            for i, a in zip(running, acts, strict=True):
                ep = slots[i]
                if ep.step(ep.pol.act(ep.obs, ep.dr, learner_action=a)):
                    done.append(ep.result())
                    del slots[i]
                    if todo:
                        start(i)
        return done

    def close(self) -> None:
        for p in self.policies:
            p.close()
        for env in self.envs:
            env.close()


def recorder(spec: tuple):
    """The recording job's worker factory: ``spec`` starts with (policy, AgentOptions,
    EnvConfig, MixConfig) and ends with the batch size (see ``generate.recording_job``)."""
    policy, agent_config, env_config, mix = spec[:4]
    batch = spec[-1] if len(spec) > 7 else 1
    if batch > 1:
        return BatchRecorder(policy, agent_config, env_config, mix, batch)
    return EpisodeRecorder(policy, agent_config, env_config, mix)
