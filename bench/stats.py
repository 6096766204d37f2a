"""Shared benchmark plumbing: timing loops, robust statistics, machine facts.

Every benchmark reports medians and p99 (never means alone) and a ratio to a
baseline measured in the same run, because these machines are noisy: a figure
only means something next to a reference taken seconds apart on the same cores.
"""

from __future__ import annotations

import os
import platform
import time
from collections.abc import Callable
from typing import Any

import numpy as np


def time_calls(fn: Callable[[], object], *, repeat: int, warmup: int = 3) -> np.ndarray:
    """Wall time of ``repeat`` calls of ``fn``, seconds, ``(repeat,)``."""
    for _ in range(warmup):
        fn()
    out = np.empty(repeat)
    for i in range(repeat):
        t0 = time.perf_counter()
        fn()
        out[i] = time.perf_counter() - t0
    return out


def summary(samples_s: np.ndarray, unit: str = "us") -> dict[str, float]:
    """Median, p99, min, max and count of timing samples, in ``unit`` (us, ms or s)."""
    k = {"us": 1e6, "ms": 1e3, "s": 1.0}[unit]
    x = np.asarray(samples_s, dtype=float) * k
    return {
        f"p50_{unit}": float(np.median(x)),
        f"p99_{unit}": float(np.percentile(x, 99)),
        f"min_{unit}": float(x.min()),
        f"max_{unit}": float(x.max()),
        "runs": int(x.size),
    }


def baseline_s(repeat: int = 200) -> np.ndarray:
    """A fixed numpy workload timed in the same run: the yardstick for ratios."""
    rng = np.random.default_rng(0)
    a = rng.standard_normal((64, 64))
    return time_calls(lambda: np.linalg.svd(a), repeat=repeat)


def ratio_to_baseline(samples_s: np.ndarray, base_s: np.ndarray) -> float:
    """Median of ``samples_s`` over the median of the baseline (dimensionless)."""
    return float(np.median(samples_s) / np.median(base_s))


def machine() -> dict[str, Any]:
    """CPU model, core count and library versions, for the report."""
    cpu = platform.processor() or platform.machine()
    try:
        with open("/proc/cpuinfo", encoding="utf-8") as fh:
            cpu = next(
                (ln.split(":", 1)[1].strip() for ln in fh if ln.startswith("model name")), cpu
            )
    except OSError:
        pass
    return {
        "cpu": cpu,
        "cores": os.cpu_count(),
        "python": platform.python_version(),
        "numpy": np.__version__,
    }
