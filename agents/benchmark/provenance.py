"""What a result was measured with: package versions, the CPU and thread counts."""

from __future__ import annotations

import os
import platform
from importlib import metadata
from pathlib import Path
from typing import Any

from duck_env.simulation.cpus import available_cpus


def versions() -> dict[str, str]:
    """Versions of the packages a result depends on."""
    out = {"python": platform.python_version()}
    for name in ("duck_env", "mujoco", "gymnasium", "stable_baselines3", "torch", "numpy"):
        try:
            out[name] = metadata.version(name)
        except metadata.PackageNotFoundError:
            out[name] = "not installed"
    return out


def cpu_model() -> str:
    """The CPU's model name (``/proc/cpuinfo``; the platform's processor elsewhere)."""
    try:
        for line in Path("/proc/cpuinfo").read_text().splitlines():
            if line.startswith("model name"):
                return line.split(":", 1)[1].strip()
    except OSError:
        pass
    return platform.processor() or "unknown"


def machine(torch_threads: int) -> dict[str, Any]:
    """The CPU and the thread counts the runs used."""
    return {"cpu": cpu_model(), "cpus": os.cpu_count(), "available_cpus": available_cpus(),
            "torch_threads": torch_threads, "platform": platform.platform(),
            "kernel_threads": "min(available CPUs, n_envs) (the native vector env's default)"}
