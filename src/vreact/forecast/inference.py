"""The inference form of a trained forecaster: what every agent runs (issue 18's decision
time, issue 16's throughput).

:func:`inference_form` returns a copy of a forecaster in eval mode with

- each batch norm folded into the convolution before it (``fuse_conv_bn_eval``: the
  convolution's weights and bias absorb the normalization; the batch norm becomes an
  identity), which saves a pass over every feature map;
- the convolution weights in the channels-last layout: a one-sample call takes the same
  backend as before (oneDNN for the two larger inputs, torch's native im2col path for the
  smaller ones, by torch's size heuristic), and both run faster on this layout here at
  the 64 px frames (3.1 -> 2.5 ms for the 7 convolutions, one thread).

Together one forward of the shipped forecaster takes about 14 % less (6.8 -> 5.9 ms, one
thread, this 2-core AMD EPYC). The outputs differ from the training form's in the last
bits (up to ~3e-6 here); every agent, the sampler's training rollouts and the long head's
recordings use this form, so an agent's episodes do not depend on which path made them,
and :func:`vreact.forecast.batch_exact.batch_exact` of it still gives each row as a
one-row call does (tests/forecast/test_batch_exact.py).

The copy keeps the training form's fingerprint (``weights_fingerprint``): a sampler or a
long head trained with the forecaster accepts its inference form
(:func:`vreact.plan.learned_sampler.forecaster_fingerprint`).
"""

from __future__ import annotations

import copy

import torch
from torch import nn
from torch.nn.utils.fusion import fuse_conv_bn_eval


def fold_batch_norms(net: nn.Module) -> int:
    """Folds, in place, every BatchNorm2d that directly follows a Conv2d in an
    ``nn.Sequential`` of ``net`` (eval-mode statistics) into that convolution; the batch
    norm's slot becomes ``nn.Identity`` (so the Sequential's indices stay). Returns how many
    were folded."""
    n = 0
    for m in net.modules():
        if not isinstance(m, nn.Sequential):
            continue
        for i in range(len(m) - 1):
            if isinstance(m[i], nn.Conv2d) and isinstance(m[i + 1], nn.BatchNorm2d):
                m[i] = fuse_conv_bn_eval(m[i], m[i + 1])
                m[i + 1] = nn.Identity()
                n += 1
    return n


def inference_form(net: nn.Module) -> nn.Module:
    """A copy of forecaster ``net`` for inference only (eval mode, batch norms folded,
    channels-last convolutions); ``net`` is left as it is. Not for training: the folded
    copy has no batch statistics to update."""
    from vreact.plan.learned_sampler import forecaster_fingerprint

    fingerprint = forecaster_fingerprint(net)
    out = copy.deepcopy(net).eval()
    fold_batch_norms(out)
    for m in out.modules():
        if isinstance(m, nn.Conv2d):
            m.weight.data = m.weight.data.contiguous(memory_format=torch.channels_last)
    for p in out.parameters():
        p.requires_grad_(False)
    out.weights_fingerprint = fingerprint
    return out
