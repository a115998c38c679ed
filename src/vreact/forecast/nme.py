"""Newton's motion equation (NME): roll an object state out H steps, differentiably.

``o_{k+1} = o_k + v_k dt``, ``v_{k+1} = v_k + a dt`` with the acceleration held constant
(the paper's discretized motion equation; not learned).
"""

from __future__ import annotations

import torch

from vreact.world.scene import CONTROL_TIMESTEP


def nme_rollout(
    position: torch.Tensor,
    velocity: torch.Tensor,
    acceleration: torch.Tensor,
    horizon: int,
    dt: float = CONTROL_TIMESTEP,
) -> torch.Tensor:
    """Future positions ``o_{t+1..t+H}``, shape ``(..., H, 3)``, from ``(..., 3)`` states.

    Closed form of the recursion: ``o_{t+k} = o_t + k dt v_t + k (k - 1) / 2 dt^2 a_t``.
    Gradients flow to all three inputs.
    """
    k = torch.arange(1, horizon + 1, dtype=position.dtype, device=position.device)
    k = k.view(*([1] * (position.dim() - 1)), horizon, 1)
    o, v, a = position.unsqueeze(-2), velocity.unsqueeze(-2), acceleration.unsqueeze(-2)
    return o + k * dt * v + (k * (k - 1) / 2) * dt * dt * a
