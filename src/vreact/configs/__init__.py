"""One typed config per job: the machinery (:mod:`vreact.configs.base`) and the named
presets as data (:mod:`vreact.configs.presets`).

Each job's config is a frozen dataclass beside the job (``vreact.eval.configs``,
``vreact.data.configs``, ``vreact.task.configs``, ``vreact.train.forecaster.TrainConfig``,
...), with a help text per field; the ``vreact`` command line is generated from these
fields (:func:`add_command`), and every ``main(cfg)`` takes the dataclass or a plain dict
(unknown keys are refused, naming the allowed ones).
"""

from vreact.configs.base import (
    NoOptions,
    RolloutsOn,
    RunOn,
    add_arguments,
    add_command,
    arg,
    as_dict,
    backend_arg,
    check_keys,
    field_names,
    from_dict,
    ray_address_arg,
    settings,
)
from vreact.configs.presets import PRESET_NAMES, check_preset, preset_values

__all__ = [
    "PRESET_NAMES",
    "NoOptions",
    "RolloutsOn",
    "RunOn",
    "add_arguments",
    "add_command",
    "arg",
    "as_dict",
    "backend_arg",
    "check_keys",
    "check_preset",
    "field_names",
    "from_dict",
    "preset_values",
    "ray_address_arg",
    "settings",
]
