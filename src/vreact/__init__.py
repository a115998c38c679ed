"""vreact: Visual Reaction (learning to play catch with your drone) on MuJoCo."""

import os

# MuJoCo picks its GL backend when first imported: default to headless EGL.
os.environ.setdefault("MUJOCO_GL", "egl")
os.environ.setdefault(
    "PYOPENGL_PLATFORM", os.environ["MUJOCO_GL"] if os.environ["MUJOCO_GL"] != "glfw" else ""
)

__version__ = "0.1.0"

ENV_ID = "vreact/DroneCatch-v0"


def _register() -> None:
    import gymnasium

    if ENV_ID not in gymnasium.registry:
        gymnasium.register(id=ENV_ID, entry_point="vreact.env:DroneCatchEnv")


_register()
