"""Batched inference that is bit-identical, row by row, to one-sample inference on CPU.

Why: lockstep evaluation (``vreact evaluate --batch-size B``) runs the forecaster and the
learned sampler on B episodes at once, and an episode must not depend on B or on which
other episodes share its batch. A plain batched forward differs from B single-row
forwards in the last bits (then, through the argmin of the MPC, in whole episodes):

- ``nn.Linear`` on one row and on B rows reach different BLAS kernels (a matrix-vector
  product for one row, a blocked matrix product for B), which sum in different orders;
- ``nn.Conv2d``: for one sample torch takes its native convolution (im2col + one matrix
  product per sample) when the input is small and oneDNN's otherwise; for B > 1 it always
  takes oneDNN's, whose reduction order differs from the native one.

- transcendental element-wise functions (exp, tanh, sigmoid, softplus, cos, sin, log):
  torch runs a tensor's elements in chunks of two SIMD vectors with the vectorized
  implementation and the rest with the scalar one, and the two differ in the last bit;
  which one an element gets depends on its position in the whole tensor, so on B.

The rest of these networks (batch norm in eval mode, ReLU, softmax over a row, sums over
a row's few elements, the per-row geometry) computes each row on its own and is exact.

:func:`batch_exact` returns a view of a network (sharing its parameters: training updates
show through) whose Linear and Conv2d layers compute each row as the one-row call does:

- Linear: a batched matrix product (``torch.baddbmm``: B one-row products, each the same
  kernel as the one-row ``nn.Linear``), or a loop over the rows;
- Conv2d: one batched call on the backend (oneDNN on/off) that the one-sample call picks
  (the native backend loops over the samples with the one-sample kernel, for batches of
  up to 15 rows: it is called on chunks of :data:`NATIVE_CHUNK`), or a loop;
- the transcendental functions (:data:`ROW_FUNCTIONS`, caught with a
  ``TorchFunctionMode`` while the view's forward runs): one call per row.

Which form is exact is decided once per layer and input shape (batch size included:
oneDNN and MKL block on it, and a form exact for 2 rows can differ for 16) by a probe
(random rows against one-row calls) and cached, so it follows the torch build rather than
hard-coding its heuristics; a layer for which no batched form matches loops over the rows
(exact by construction). A batch of one row calls the layer itself. Tested for the shipped
forecaster and sampler (tests/forecast/test_batch_exact.py).
"""

from __future__ import annotations

import copy

import torch
from torch import nn
from torch.nn import functional as F
from torch.overrides import TorchFunctionMode

__all__ = ["ROW_FUNCTIONS", "BatchExact", "batch_exact"]

_NAMES = ("exp", "tanh", "sigmoid", "cos", "sin", "log", "log1p", "expm1", "erf", "atan")
ROW_FUNCTIONS = frozenset(
    [getattr(torch, n) for n in _NAMES]
    + [getattr(torch.Tensor, n) for n in _NAMES]
    + [F.softplus, torch.logaddexp, torch.Tensor.pow, torch.pow, torch.atan2]
)


def _probe(layer: nn.Module, shape: tuple, forms: dict, one=None) -> str:
    """The first form in ``forms`` (name -> fn(layer, x)) whose rows equal one-row calls
    (``one(layer, row)``; default: the layer itself) on a random input of ``shape`` (the
    batch size included: kernels block on it); "loop" if none does."""
    g = torch.Generator().manual_seed(12345)
    p = next(layer.parameters())
    x = torch.randn(shape, generator=g).to(device=p.device, dtype=p.dtype)
    with torch.no_grad():
        single = _loop(layer, x, one)
        for name, fn in forms.items():
            if torch.equal(fn(layer, x), single):
                return name
    return "loop"


def _loop(layer: nn.Module, x: torch.Tensor, one=None) -> torch.Tensor:
    if one is None:
        return torch.cat([layer(x[i : i + 1]) for i in range(x.shape[0])])
    return torch.cat([one(layer, x[i : i + 1]) for i in range(x.shape[0])])


def _linear_bmm(layer: nn.Linear, x: torch.Tensor) -> torch.Tensor:
    b = x.shape[0]
    w = layer.weight.t()[None].expand(b, -1, -1)
    if layer.bias is None:
        return torch.bmm(x[:, None, :], w)[:, 0]
    return torch.baddbmm(layer.bias[None, None].expand(b, 1, -1), x[:, None, :], w)[:, 0]


NATIVE_CHUNK = 8  # rows: torch's native convolution changes its kernel at a batch of 16


def _conv_backend(enabled: bool, chunk: int | None = None):
    def fn(layer: nn.Conv2d, x: torch.Tensor) -> torch.Tensor:
        mkldnn = torch.backends.mkldnn
        before = mkldnn.enabled
        mkldnn.enabled = enabled  # (mkldnn.flags() would also reset its other flags)
        try:
            if chunk is None or x.shape[0] <= chunk:
                return layer(x)
            return torch.cat([layer(c) for c in torch.split(x, chunk)])
        finally:
            mkldnn.enabled = before

    return fn


LINEAR_FORMS = {"bmm": _linear_bmm}
CONV_FORMS = {
    "onednn": _conv_backend(True),
    "native": _conv_backend(False, NATIVE_CHUNK),
}


class _Exact(nn.Module):
    """Wraps a Linear or Conv2d (not a copy: its parameters are the original's). A row is
    computed as ``one(layer, row)`` does (default: the layer's own one-row call)."""

    def __init__(self, layer: nn.Module, forms: dict, one=None):
        super().__init__()
        self.layer = layer
        self.forms = forms
        self.one = one
        # (input shape with the batch size, dtype, torch threads) -> form
        self.chosen: dict[tuple, str] = {}

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        if x.shape[0] == 1 or x.dim() < 2:
            return self.layer(x) if self.one is None else self.one(self.layer, x)
        shape = tuple(x.shape)
        key = (shape, x.dtype, torch.get_num_threads())  # kernels block on each
        form = self.chosen.get(key)
        if form is None:
            form = self.chosen[key] = _probe(self.layer, shape, self.forms, self.one)
        if form == "loop":
            return _loop(self.layer, x, self.one)
        return self.forms[form](self.layer, x)


class _RowFunctions(TorchFunctionMode):
    """Runs :data:`ROW_FUNCTIONS` on a tensor of ``batch`` rows once per row."""

    def __init__(self, batch: int):
        super().__init__()
        self.batch = batch

    def __torch_function__(self, func, types, args=(), kwargs=None):
        kwargs = kwargs or {}
        x = args[0] if args else None
        if (
            func in ROW_FUNCTIONS
            and isinstance(x, torch.Tensor)
            and x.dim() >= 1
            and x.shape[0] == self.batch
            and all(not isinstance(a, torch.Tensor) or a.dim() == 0 for a in args[1:])
        ):
            return torch.cat([func(x[i : i + 1], *args[1:], **kwargs) for i in range(self.batch)])
        return func(*args, **kwargs)


def _view(net: nn.Module, wrap=None) -> nn.Module:
    """A shallow copy of ``net`` whose Linear and Conv2d layers are wrapped (``wrap(layer)``:
    an :class:`_Exact`, or None to keep the layer; default: :func:`batch_exact`'s)."""
    wrap = wrap or _exact_layer
    if (wrapped := wrap(net)) is not None:
        return wrapped
    view = copy.copy(net)
    view._modules = {name: _view(m, wrap) for name, m in net._modules.items()}
    return view


def _exact_layer(layer: nn.Module) -> nn.Module | None:
    if isinstance(layer, nn.Linear):
        return _Exact(layer, LINEAR_FORMS)
    if isinstance(layer, nn.Conv2d):
        return _Exact(layer, CONV_FORMS)
    return None


class BatchExact(nn.Module):
    """``batch_exact(net)``: call it as ``net`` (the first argument's dim 0 is the batch);
    ``.net`` is the original."""

    def __init__(self, net: nn.Module):
        super().__init__()
        self.net = net
        self.view = _view(net)

    def forward(self, *args, **kwargs):
        if args[0].shape[0] == 1:
            return self.net(*args, **kwargs)
        return self.batched_forward(*args, **kwargs)

    def batched_forward(self, *args, **kwargs):
        """The view's forward (B > 1 rows), with the row functions caught."""
        with _RowFunctions(args[0].shape[0]):
            return self.view(*args, **kwargs)


def batch_exact(net: nn.Module) -> BatchExact:
    """A view of ``net`` whose forward on B rows gives, row by row, bit for bit, what B
    one-row forwards of ``net`` give (see the module docstring). Shares ``net``'s
    parameters and buffers (training updates show through). Use it in eval mode (batch
    norm in training mode mixes rows by design)."""
    return BatchExact(net)
