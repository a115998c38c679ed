"""Optional dependencies: which ``vreact[...]`` extra brings which module.

``pip install vreact`` gives the env (``vreact/DroneCatch-v0``) with its rendering; the
agents, planners, training, dataset recording and export need ``vreact[train]``, the Ray
backend ``vreact[ray]`` (``vreact[all]``: everything). A command that imports a module of a
missing extra fails with :class:`~vreact.errors.MissingExtraError` naming the extra, which
the CLI prints and exits 2.
"""

from __future__ import annotations

import contextlib
from collections.abc import Iterator

from vreact.errors import MissingExtraError

# top-level module -> the extra that installs it
EXTRA_OF: dict[str, str] = {
    "torch": "train",
    "torchvision": "train",
    "stable_baselines3": "train",
    "tensorboard": "train",
    "safetensors": "train",
    "filterpy": "train",
    "matplotlib": "train",
    "h5py": "train",
    "ray": "ray",
}


def missing_extra(error: ImportError, what: str = "this command") -> MissingExtraError | None:
    """The :class:`MissingExtraError` for ``error`` if it is a module of an extra that is
    not installed, else None (a real bug, or a module no extra provides)."""
    if not isinstance(error, ModuleNotFoundError) or not error.name:
        return None
    top = error.name.split(".", 1)[0]
    extra = EXTRA_OF.get(top)
    if extra is None:
        return None
    return MissingExtraError(
        f"{what} needs {top}, which is not installed: it comes with the '{extra}' extra, "
        f"pip install 'vreact[{extra}]' (or 'vreact[all]' for everything)"
    )


@contextlib.contextmanager
def extras_required(what: str = "this command") -> Iterator[None]:
    """Turn the import of a missing extra's module inside the block into a
    :class:`MissingExtraError` that names the extra."""
    try:
        yield
    except ImportError as e:
        err = missing_extra(e, what)
        if err is None:
            raise
        raise err from e
