"""What an episode's arithmetic depends on beyond the code: library versions and float kernels.

Two things decide whether an episode replays bit for bit:

- **the versions** (:func:`versions`) of the libraries that compute it: MuJoCo (the
  physics), numpy (the planners' and the env's array code), torch (the networks). The lock
  (``requirements.lock``) fixes them; a record made with another version is stale, not
  drifted, and ``vreact report results --check`` refuses it before any replay;
- **the float kernels** (:func:`kernel_set`) the CPU makes those libraries pick: torch's CPU
  capability (``ATEN_CPU_CAPABILITY`` overrides it), numpy's SIMD loops
  (``NPY_DISABLE_CPU_FEATURES``) and the core type of numpy's OpenBLAS
  (``OPENBLAS_CORETYPE``), and the machine type.

Measured (docs/reproducibility.md): on an AVX-512 AMD EPYC, the committed records (made on
an AVX2 one) replay exactly once all three kernel choices are set back to AVX2 / Haswell
(:func:`emulation_env`); with torch's and numpy's SIMD set back but OpenBLAS left on its
SkylakeX kernels, the oracle's min_distance differed in its last bits. A set that a CPU can
emulate is therefore replayed exactly under emulation."""

from __future__ import annotations

import platform

# the libraries whose version decides an episode (record key -> distribution name)
VERSIONED = {"mujoco": "mujoco", "numpy": "numpy", "torch": "torch"}
# the kernel keys compared between records (``mujoco`` sat here before versions were kept)
KERNEL_KEYS = ("torch_cpu_capability", "numpy_simd", "numpy_blas", "machine")
# numpy's x86 SIMD levels, lowest first, and what each needs set back to emulate it
# (OpenBLAS core type, torch capability, oneDNN ISA): the one numpy's highest level names
X86_LEVELS = {
    "X86_V3": {
        "OPENBLAS_CORETYPE": "Haswell",
        "ATEN_CPU_CAPABILITY": "avx2",
        "ONEDNN_MAX_CPU_ISA": "AVX2",
        "MKL_ENABLE_INSTRUCTIONS": "AVX2",
    },
    "X86_V4": {
        "OPENBLAS_CORETYPE": "SkylakeX",
        "ATEN_CPU_CAPABILITY": "avx512",
        "ONEDNN_MAX_CPU_ISA": "AVX512_CORE",
        "MKL_ENABLE_INSTRUCTIONS": "AVX512",
    },
}


def numpy_simd() -> list[str]:
    """numpy's enabled SIMD features (its dispatch picks among these)."""
    try:
        from numpy._core._multiarray_umath import __cpu_features__ as feats
    except ImportError:  # numpy < 2
        from numpy.core._multiarray_umath import __cpu_features__ as feats
    return sorted(k for k, v in feats.items() if v)


def numpy_targets(simd: list[str]) -> list[str]:
    """The features of ``simd`` that numpy's dispatch chooses by (its baseline and dispatch
    targets, e.g. X86_V3, X86_V4, AVX512_ICL): the ones that decide its kernels (a CPU
    feature numpy does not dispatch on, or one ``NPY_DISABLE_CPU_FEATURES`` cannot turn off,
    does not)."""
    try:
        from numpy._core import _multiarray_umath as m
    except ImportError:  # numpy < 2
        from numpy.core import _multiarray_umath as m
    targets = set(m.__cpu_baseline__) | set(m.__cpu_dispatch__)
    return sorted(set(simd) & targets)


def numpy_blas() -> str | None:
    """The kernel family of numpy's own BLAS ("openblas:Haswell"), through threadpoolctl;
    None where it cannot be told."""
    import numpy as np

    try:
        from threadpoolctl import threadpool_info
    except ImportError:
        return None
    np.dot(np.ones((2, 2)), np.ones((2, 2)))  # the BLAS is loaded with numpy; use it once
    for lib in threadpool_info():
        if lib.get("user_api") == "blas" and "numpy" in str(lib.get("filepath", "")):
            if not lib.get("architecture"):
                return None  # a BLAS that does not say its kernels: unknown
            return f"{lib.get('internal_api')}:{lib.get('architecture')}"
    return None


def versions() -> dict:
    """{library: version} of the libraries in :data:`VERSIONED` installed here."""
    from importlib import metadata

    out = {}
    for key, dist in VERSIONED.items():
        try:
            out[key] = metadata.version(dist)
        except metadata.PackageNotFoundError:
            out[key] = None
    return out


def kernel_set() -> dict:
    """What decides the float kernels here: torch's CPU capability, numpy's enabled SIMD
    features and BLAS kernel family, and the machine type (plus, for records made before
    :func:`versions` was kept, the MuJoCo version)."""
    import mujoco
    import torch

    return {
        "torch_cpu_capability": str(torch.backends.cpu.get_cpu_capability()),
        "numpy_simd": numpy_simd(),
        "numpy_blas": numpy_blas(),
        "mujoco": str(mujoco.__version__),
        "machine": platform.machine(),
    }


def recorded_versions(summary: dict) -> dict:
    """The library versions a summary was recorded with; None for a library the record does
    not name (records from before versions were kept name only MuJoCo, in ``kernels``)."""
    got = dict(summary.get("versions") or {})
    old = (summary.get("kernels") or {}).get("mujoco")
    if got.get("mujoco") is None and old is not None:
        got["mujoco"] = old
    return {k: got.get(k) for k in VERSIONED}


def version_mismatch(recorded: dict, here: dict) -> dict:
    """{library: (recorded, here)} for each library named on both sides whose version
    differs."""
    return {
        k: (recorded[k], here.get(k))
        for k in VERSIONED
        if recorded.get(k) is not None and recorded[k] != here.get(k)
    }


def kernel_differences(recorded: dict | None, here: dict, missing_differs: bool = True) -> list:
    """The kernel keys on which a recorded set and this one differ (numpy's SIMD compared on
    :func:`numpy_targets`); a key the record lacks is unknown, a difference unless
    ``missing_differs`` is False."""
    recorded = recorded or {}
    out = []
    for k in KERNEL_KEYS:
        if k not in recorded:
            if missing_differs:
                out.append(k)
            continue
        a, b = recorded[k], here.get(k)
        if k == "numpy_simd":
            a, b = numpy_targets(a or []), numpy_targets(b or [])
        if a != b:
            out.append(k)
    return out


def same_kernels(recorded: dict | None, here: dict) -> bool:
    """Whether a recorded kernel set is this one (a key the record lacks is unknown: not
    the same)."""
    return bool(recorded) and not kernel_differences(recorded, here)


def simd_level(simd: list[str]) -> str | None:
    """The highest x86 level of :data:`X86_LEVELS` among numpy's enabled features."""
    levels = [lv for lv in X86_LEVELS if lv in simd]
    return levels[-1] if levels else None


def emulation_env(recorded: dict | None, here: dict) -> dict | None:
    """The environment variables that make this CPU compute with a recorded kernel set (to
    be set before numpy and torch are imported), or None where it cannot: another machine
    type, a recorded numpy feature this CPU lacks, or an x86 level this module does not
    know. A record without ``numpy_blas`` takes its numpy level's OpenBLAS core type."""
    if not recorded or recorded.get("machine") != here.get("machine"):
        return None
    rec_simd, our_simd = recorded.get("numpy_simd") or [], here.get("numpy_simd") or []
    level = simd_level(rec_simd)
    if level is None or not set(rec_simd) <= set(our_simd):
        return None
    env = dict(X86_LEVELS[level])
    if recorded.get("torch_cpu_capability"):
        env["ATEN_CPU_CAPABILITY"] = str(recorded["torch_cpu_capability"]).lower()
    blas = recorded.get("numpy_blas")
    if blas and blas.startswith("openblas:") and blas.split(":", 1)[1] not in ("", "None"):
        env["OPENBLAS_CORETYPE"] = blas.split(":", 1)[1]
    extra = numpy_targets(sorted(set(our_simd) - set(rec_simd)))
    if extra:
        env["NPY_DISABLE_CPU_FEATURES"] = " ".join(extra)
    return env
