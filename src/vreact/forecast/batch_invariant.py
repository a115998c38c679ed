"""A forecaster forward whose rows do not depend on the batch, at batched speed (issue 35,
item 2).

:func:`vreact.forecast.batch_exact.batch_exact` reproduces, row by row, what torch's own
one-row call computes; that call's arithmetic is the slow one. For one row torch takes its
native convolution for the small inputs (im2col and one matrix product per sample) and a
matrix-vector product for a Linear, and no batched kernel gives those bits: the exact view
runs the native convolutions sample by sample, the Linears as B one-row products, and so
costs 1.6-1.9x the plain batched forward per row (docs/speed.md).

:func:`batch_invariant` changes the one-row arithmetic instead, to one that the batched
kernels share, so that one batched call gives every row as one row alone does:

- Conv2d: oneDNN's convolution at every batch size, one row included
  (``torch.mkldnn_convolution``; torch's own one-row call takes the native kernel for the
  small inputs);
- Linear: the blocked matrix product, never the matrix-vector one: rows are padded with
  zeros to :data:`MIN_ROWS` and the outputs to :data:`MIN_OUT` (MKL takes other kernels
  below 4 rows, and for a single output, at some batch sizes);
- the transcendental element-wise functions (tanh, sigmoid, exp, cos, sin: torch runs a
  tensor's elements in chunks of two SIMD vectors on the vectorized path and the rest on
  the scalar one, which splits a batch by position): each row is padded to a multiple of
  :data:`ROW_PAD` elements, so that every element takes the vectorized path at any batch
  size (the forecaster's Tanh and Sigmoid modules, and its calls through
  :func:`vreact.forecast.model.rowwise`).

No ``TorchFunctionMode`` is needed (``batch_exact``'s costs about 1.8 ms of an 8-row
forward of about 9 ms here: it sees every torch call of the forward).

Every batched form is still checked, once per layer and input shape (batch size included),
against row-by-row calls of the one-row form; a layer whose batched form differs loops over
its rows (exact by construction), so the invariance does not rest on these kernels' current
heuristics (tests/forecast/test_batch_invariant.py). Off the CPU (``--device cuda``) the
layers run as they are.

The one-row arithmetic differs from torch's own in the last bits, so an agent that runs this
form (the learned agents' ``forward`` ``invariant``, their default) plays other episodes
than one that runs torch's own (``exact``): records name ``invariant``, and a record without
``forward`` (every record made before the option, and ``exact``'s) replays as ``exact``.
"""

from __future__ import annotations

import torch
from torch import nn
from torch.nn import functional as F

from vreact.forecast.batch_exact import _Exact, _view
from vreact.forecast.model import ROWWISE

__all__ = ["MIN_OUT", "MIN_ROWS", "ROW_PAD", "BatchInvariant", "batch_invariant", "row_padded"]

MIN_ROWS = 4  # rows: below this MKL's float matrix product takes other kernels (probed here)
MIN_OUT = 4  # output features: one output takes a matrix-vector kernel at some batch sizes
# elements: a multiple of two SIMD vectors of floats on every x86 kernel set (AVX-512: 2 x 16)
ROW_PAD = 64


def _on_cpu_float(x: torch.Tensor) -> bool:
    return x.device.type == "cpu" and x.dtype == torch.float32


def conv_onednn(layer: nn.Conv2d, x: torch.Tensor) -> torch.Tensor:
    """``layer(x)`` on oneDNN's convolution, whatever the batch size (on the CPU)."""
    if not _on_cpu_float(x) or layer.padding_mode != "zeros" or isinstance(layer.padding, str):
        return layer(x)
    if layer.weight.is_contiguous(memory_format=torch.channels_last) and x.dim() == 4:
        x = x.contiguous(memory_format=torch.channels_last)  # as torch's own call: the weight's
    return torch.mkldnn_convolution(
        x, layer.weight, layer.bias, layer.padding, layer.stride, layer.dilation, layer.groups
    )


def _padded_weights(layer: nn.Linear) -> tuple[torch.Tensor, torch.Tensor | None]:
    """The layer's weight and bias with zero outputs up to :data:`MIN_OUT` (cached while the
    parameters are unchanged)."""
    w, b = layer.weight, layer.bias
    if w.shape[0] >= MIN_OUT:
        return w, b
    key = (w.data_ptr(), w._version, None if b is None else (b.data_ptr(), b._version))
    cached = layer.__dict__.get("_vreact_padded")
    if cached is None or cached[0] != key:
        k, out = w.shape[1], w.shape[0]
        with torch.no_grad():
            wp = torch.cat([w, w.new_zeros(MIN_OUT - out, k)])
            bp = None if b is None else torch.cat([b, b.new_zeros(MIN_OUT - out)])
        cached = layer.__dict__["_vreact_padded"] = (key, wp, bp)
    return cached[1], cached[2]


def linear_padded(layer: nn.Linear, x: torch.Tensor) -> torch.Tensor:
    """``layer(x)`` as a matrix product of at least :data:`MIN_ROWS` rows and
    :data:`MIN_OUT` outputs (zero padding, dropped from the result)."""
    if not _on_cpu_float(x):
        return layer(x)
    if x.dim() != 2:
        lead = x.shape[:-1]
        return linear_padded(layer, x.reshape(-1, x.shape[-1])).reshape(*lead, -1)
    n, out = x.shape[0], layer.out_features
    if n < MIN_ROWS:
        x = torch.cat([x, x.new_zeros(MIN_ROWS - n, x.shape[1])])
    w, b = _padded_weights(layer)
    y = F.linear(x, w, b)
    return y if (n >= MIN_ROWS and out >= MIN_OUT) else y[:n, :out]


def row_padded(fn, x: torch.Tensor) -> torch.Tensor:
    """``fn(x)`` (element-wise) with each row of ``x`` (its dim 0 is the batch) padded with
    zeros to a multiple of :data:`ROW_PAD` elements in a contiguous tensor, so that torch's
    vectorized path computes every element whatever the batch size."""
    if not _on_cpu_float(x) or x.dim() == 0:
        return fn(x)
    b = x.shape[0]
    rows = x.reshape(b, -1)
    n = rows.shape[1]
    width = -(-n // ROW_PAD) * ROW_PAD
    if width == n and rows.is_contiguous():
        return fn(rows).reshape(x.shape)  # (a strided x was copied into rows: vectorized)
    padded = torch.cat([rows, rows.new_zeros(b, width - n)], dim=1)
    return fn(padded)[:, :n].reshape(x.shape)


class _RowPadded(nn.Module):
    """An element-wise activation module (Tanh, Sigmoid) run through :func:`row_padded`."""

    def __init__(self, fn):
        super().__init__()
        self.fn = fn

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        return row_padded(self.fn, x)


def _invariant_layer(layer: nn.Module) -> nn.Module | None:
    if isinstance(layer, nn.Linear):
        return _Exact(layer, {"batched": linear_padded}, one=linear_padded)
    if isinstance(layer, nn.Conv2d):
        return _Exact(layer, {"batched": conv_onednn}, one=conv_onednn)
    if isinstance(layer, nn.Tanh):
        return _RowPadded(torch.tanh)
    if isinstance(layer, nn.Sigmoid):
        return _RowPadded(torch.sigmoid)
    return None


class BatchInvariant(nn.Module):
    """``batch_invariant(net)``: called as ``net`` (the first argument's dim 0 is the batch);
    other attributes (``cfg``, ``weights_fingerprint``, ...) are the network's. ``.net`` is
    the original."""

    batch_invariant = True  # its rows are the same in any batch: no batch_exact view needed

    def __init__(self, net: nn.Module):
        super().__init__()
        self.net = net
        self.view = _view(net, _invariant_layer)

    def forward(self, *args, **kwargs):
        token = ROWWISE.set(row_padded)
        try:
            return self.view(*args, **kwargs)
        finally:
            ROWWISE.reset(token)

    def __getattr__(self, name: str):
        try:
            return super().__getattr__(name)
        except AttributeError:
            return getattr(self.net, name)


def batch_invariant(net: nn.Module) -> BatchInvariant:
    """A view of ``net`` (sharing its parameters) whose forward gives each row the same bits
    in any batch, one row alone included, and costs about what a plain batched forward does
    (see the module docstring). For inference (eval mode)."""
    return BatchInvariant(net)
