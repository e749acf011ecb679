"""duck_env: a Gymnasium/MuJoCo underwater vehicle driven by duck-webbed-foot paddles.

``import duck_env`` registers ``duck_env/DuckSwim-v0``; ``gymnasium.make(
"duck_env:duck_env/DuckSwim-v0")`` imports this package first, so it needs no prior import.
"""

from gymnasium.envs.registration import register, registry

from duck_env.config import DuckConfig, HullConfig, MechanismConfig, StopConfig
from duck_env.sim import DuckSim, SimulationDiverged

__version__ = "0.1.0"

ENV_ID = "duck_env/DuckSwim-v0"

if ENV_ID not in registry:
    register(
        id=ENV_ID,
        entry_point="duck_env.envs.duck_swim:DuckSwimEnv",
        vector_entry_point="duck_env.envs.duck_swim_vector:DuckSwimVectorEnv",
        max_episode_steps=None,  # the env truncates itself at episode_seconds
    )

__all__ = [
    "ENV_ID",
    "DuckConfig",
    "DuckSim",
    "HullConfig",
    "MechanismConfig",
    "SimulationDiverged",
    "StopConfig",
]
