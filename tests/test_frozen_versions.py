"""Registered env versions stay bit for bit what they were.

``tests/data/v0_trajectory.json`` was recorded on the code before any v1 change, and
``tests/data/v1_trajectory.json`` on v1's code before the per-simulation parameter channel
(currents, randomization; commit eea31ac), and ``tests/data/v2_trajectory.json`` on v2's
code as it was registered, on both backends: the paper's drive and a
seeded random policy, 300 control steps each, from the env with its default arguments and
reset seed 0. Floats are stored as ``float.hex`` so the comparison is exact. Regenerate
only for a deliberate, documented change of that version:
``python tests/test_frozen_versions.py v0`` (or ``v1``, ``v2``).
"""

from __future__ import annotations

import json
import math
import sys
from pathlib import Path

import gymnasium as gym
import numpy as np
import pytest

DATA = Path(__file__).with_name("data")
STEPS = 300
# info entries recorded per version (v1 renamed v0's fin_force and stop_force)
INFO_KEYS = {"v0": ("fin_force", "stop_force", "power"),
             "v1": ("fin_thrust", "stop_torque", "power", "electrical_power")}
INFO_KEYS["v2"] = INFO_KEYS["v1"]


def trajectory(version: str, backend: str, policy: str) -> dict[str, list[str]]:
    """Observations, rewards and a few info entries of one episode prefix, as hex."""
    env = gym.make(f"duck_env:duck_env/DuckSwim-{version}", backend=backend)
    obs, _ = env.reset(seed=0)
    rng = np.random.default_rng(1)
    rows: dict[str, list] = {"obs": [], "reward": [], **{key: [] for key in INFO_KEYS[version]}}
    for k in range(STEPS):
        if policy == "sinusoid":  # open-loop torque at t0 = 1 s
            action = np.full(2, math.sin(2 * math.pi * k * env.unwrapped.dt))
        else:
            action = rng.uniform(-1, 1, 2)
        obs, reward, terminated, truncated, info = env.step(action)
        if k % 10 == 9:
            rows["obs"] += obs.tolist()
            rows["reward"].append(reward)
            for key in INFO_KEYS[version]:
                rows[key] += info[key].tolist()
    env.close()
    return {key: [float(v).hex() for v in values] for key, values in rows.items()}


@pytest.mark.filterwarnings("ignore:.*is out of date")
@pytest.mark.parametrize("policy", ["sinusoid", "random"])
@pytest.mark.parametrize("backend", ["c", "numpy"])
@pytest.mark.parametrize("version", ["v0", "v1", "v2"])
def test_version_reproduces_its_stored_trajectory_bit_for_bit(version, backend, policy):
    """Version contract (Gymnasium's): a registered env version never changes its results.
    For v1 this also checks that still water and nominal coefficients on the parameter
    channel leave the physics exactly as before the channel existed."""
    stored = json.loads((DATA / f"{version}_trajectory.json").read_text())[f"{backend}/{policy}"]
    now = trajectory(version, backend, policy)
    assert set(stored) == set(now)
    for key, values in stored.items():
        pairs = zip(values, now[key], strict=True)
        first = next((i for i, (a, b) in enumerate(pairs) if a != b), None)
        assert first is None, (f"{key}[{first}] changed: {float.fromhex(values[first])!r} "
                               f"-> {float.fromhex(now[key][first])!r}")


if __name__ == "__main__":
    sys.path.insert(0, str(Path(__file__).resolve().parents[1]))
    version = sys.argv[1]
    target = DATA / f"{version}_trajectory.json"
    target.write_text(json.dumps({f"{b}/{p}": trajectory(version, b, p) for b in ("c", "numpy")
                                  for p in ("sinusoid", "random")}, indent=0))
    print(f"wrote {target}")
