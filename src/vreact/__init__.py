"""vreact: Visual Reaction (learning to play catch with your drone) on MuJoCo."""

import os

# MuJoCo picks its GL backend when first imported: default to headless EGL.
os.environ.setdefault("MUJOCO_GL", "egl")
os.environ.setdefault(
    "PYOPENGL_PLATFORM", os.environ["MUJOCO_GL"] if os.environ["MUJOCO_GL"] != "glfw" else ""
)

# Mesa's llvmpipe (the CPU EGL renderer) rasterizes in the calling thread instead of a
# thread pool: the pool does not survive fork(), so a process forked after rendering (e.g.
# gymnasium's AsyncVectorEnv, whose default start method is fork) would hang on its first
# frame; at our frame sizes the pool brings no speed (benchmarks/env_throughput.py).
os.environ.setdefault("LP_NUM_THREADS", "0")

__version__ = "0.2.0"

ENV_ID = "vreact/DroneCatch-v0"
# env.step calls in an episode: 50 control steps (rules.MAX_STEPS) of which reset takes the
# 2 passive ones (rules.N_PASSIVE_FRAMES - 1); the env truncates itself there too. A constant
# here, not imported, so that `import vreact` stays light (tests check it against rules).
MAX_EPISODE_STEPS = 48


def _register() -> None:
    import gymnasium

    if ENV_ID not in gymnasium.registry:
        gymnasium.register(
            id=ENV_ID,
            entry_point="vreact.env:DroneCatchEnv",
            max_episode_steps=MAX_EPISODE_STEPS,
        )


_register()
