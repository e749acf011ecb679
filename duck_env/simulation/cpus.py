"""How many CPUs this process may use (for the compiled kernel's thread count)."""

from __future__ import annotations

import math
import os
import sys
from pathlib import Path


def available_cpus() -> int:
    """CPUs this process may use: its affinity mask, capped by the cgroup v2 CPU quotas
    of its cgroup and the cgroups above it (containers often limit CPU time without
    hiding the cores; cgroup v1 quotas are not read), and inside a Ray actor (an RLlib
    env runner) by the CPUs Ray gave it (:func:`ray_actor_cpus`): Ray runs many actors
    per node, each of which would otherwise start a kernel thread per core."""
    try:
        count = len(os.sched_getaffinity(0))
    except AttributeError:  # not on Linux
        count = os.cpu_count() or 1
    for quota in _cgroup_cpu_quotas():
        count = min(count, max(1, math.ceil(quota)))
    share = ray_actor_cpus()
    return count if share is None else min(count, share)


def ray_actor_cpus() -> int | None:
    """The CPUs Ray assigned to this process if it is a Ray actor (at least 1: an actor
    given none, or a fraction, still runs on one), else ``None``. Reads Ray only if it is
    already imported."""
    ray = sys.modules.get("ray")
    if ray is None or not hasattr(ray, "is_initialized") or not ray.is_initialized():
        return None
    try:
        context = ray.get_runtime_context()
        if context.get_actor_id() is None:  # the driver, or a plain task
            return None
        cpus = context.get_assigned_resources().get("CPU", 0.0)
    except Exception:  # a Ray without these calls: no share known
        return None
    return max(1, math.floor(cpus))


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
