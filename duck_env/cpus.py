"""How many CPUs this process may use (for the compiled kernel's thread count)."""

from __future__ import annotations

import math
import os
from pathlib import Path


def available_cpus() -> int:
    """CPUs this process may use: its affinity mask, capped by the cgroup v2 CPU quotas
    of its cgroup and the cgroups above it (containers often limit CPU time without
    hiding the cores). cgroup v1 quotas are not read."""
    try:
        count = len(os.sched_getaffinity(0))
    except AttributeError:  # not on Linux
        count = os.cpu_count() or 1
    for quota in _cgroup_cpu_quotas():
        count = min(count, max(1, math.ceil(quota)))
    return count


def _cgroup_cpu_quotas(root: Path = Path("/sys/fs/cgroup"),
                       membership: Path = Path("/proc/self/cgroup")) -> list[float]:
    """CPU quotas (in CPUs) on the path from this process's cgroup v2 to the root."""
    try:
        lines = membership.read_text().splitlines()
        own = next(line.split("::", 1)[1] for line in lines if line.startswith("0::"))
    except (OSError, StopIteration):
        own = "/"
    folder, quotas = root / own.lstrip("/"), []
    while True:
        try:
            limit, period = (folder / "cpu.max").read_text().split()[:2]
            if limit != "max":
                quotas.append(int(limit) / int(period))
        except (OSError, ValueError):
            pass
        if folder == root or root not in folder.parents:
            return quotas
        folder = folder.parent
