"""Let LLVM use 512-bit vectors on CPUs that have AVX-512 (must run before Numba loads).

LLVM's default tuning on AVX-512 CPUs prefers 256-bit vectors; the tile kernel's lane
loops run ≈ 1.3× faster with 512-bit ones. Element-wise IEEE arithmetic without fused
multiply-add gives the same bits at any vector width, so this changes speed only. It is
skipped when Numba is already imported, when NUMBA_CPU_FEATURES is set, or when
PPCRL_VECTOR_WIDTH=256.
"""

import os
import sys


def prefer_wide_vectors() -> None:
    """Set NUMBA_CPU_FEATURES to the host's features plus -prefer-256-bit (AVX-512 only)."""
    if (
        "numba" in sys.modules
        or "NUMBA_CPU_FEATURES" in os.environ
        or os.environ.get("PPCRL_VECTOR_WIDTH") == "256"
    ):
        return
    try:
        import llvmlite.binding as ll

        features = ll.get_host_cpu_features().flatten()
    except Exception:  # pragma: no cover - llvmlite without host detection
        return
    if "+avx512f" in features.split(","):
        os.environ["NUMBA_CPU_FEATURES"] = features + ",-prefer-256-bit"
