"""The long-horizon agents' val-chosen settings (docs/models.md): the defaults of their
configs (:mod:`vreact.agents.zoo.long`), read by their planner (:mod:`vreact.agents.long`)."""

from __future__ import annotations

# horizon H (steps), n_samples per CEM iteration, CEM iterations, cost, time_weight (cost
# per s until the catch); ours-long: fit_window (estimates in the fit) and the rest
LONG_DEFAULTS: dict[str, dict] = {
    "oracle-long": {
        "horizon": 48,
        "n_samples": 256,
        "iterations": 3,
        "cost": "catch",
        "time_weight": 1.0,
    },
    "ours-long": {
        "horizon": 48,
        # val (200 throws, the defaults otherwise): N 16 -> 87.5 %, 64 -> 87.5 %, 256 ->
        # 86.5 %; one decision 8.9 / 9.5 / 11.6 ms here: the cheapest of the val-best
        "n_samples": 16,
        "iterations": 3,
        "cost": "catch",
        "time_weight": 30.0,  # val: 1 -> 74 %, 10 -> 77 %, 30 -> 79 %, 100 -> 39.5 %
        "fit_window": 0,
        "long_head": "shipped",  # val (time weight 30): none 79.0 %, see docs/models.md
        "uncertainty_weight": 0.0,
        "futures": 0,  # futures scored beside the forecast (plan/long_horizon.py)
        "future_spread": 1.0,  # stds each future is off the forecast
        "camera_aim": "ballistic",
    },
}
