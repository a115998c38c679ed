"""The float kernel set a run computes with: episodes replay exactly only on the same one.

torch picks its CPU kernels by the CPU's capability (``ATEN_CPU_CAPABILITY`` overrides it),
numpy its SIMD loops by the CPU's features (``NPY_DISABLE_CPU_FEATURES``), and MuJoCo's
version fixes its physics. Replaying 40 val episodes per agent with AVX2 kernels instead of
AVX-512 ones (docs/reproducibility.md) changed min_distance in 0 (oracle) to 40 (ours-full)
episodes and the outcome in at most 2 of 40 (ours-uniform)."""

from __future__ import annotations

import platform


def numpy_simd() -> list[str]:
    """numpy's enabled SIMD features (its dispatch picks among these)."""
    try:
        from numpy._core._multiarray_umath import __cpu_features__ as feats
    except ImportError:  # numpy < 2
        from numpy.core._multiarray_umath import __cpu_features__ as feats
    return sorted(k for k, v in feats.items() if v)


def kernel_set() -> dict:
    """What decides the float kernels here: torch's CPU capability, numpy's enabled SIMD
    features, the MuJoCo version and the machine type."""
    import mujoco
    import torch

    return {
        "torch_cpu_capability": str(torch.backends.cpu.get_cpu_capability()),
        "numpy_simd": numpy_simd(),
        "mujoco": str(mujoco.__version__),
        "machine": platform.machine(),
    }
