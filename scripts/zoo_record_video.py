"""rl-baselines3-zoo's ``record_video`` for duck_env runs (it has no ``--gym-packages``).

    python scripts/zoo_record_video.py --algo ppo --env duck_env/DuckSwim-v1 -f logs/ -n 500

Imports duck_env (which registers its envs), then runs ``rl_zoo3.record_video`` with the
same arguments; rendering is off-screen (``MUJOCO_GL=egl`` on a headless machine).
"""

import runpy
import sys

import duck_env  # noqa: F401  (registers the envs)

if __name__ == "__main__":
    sys.argv[0] = "rl_zoo3.record_video"
    runpy.run_module("rl_zoo3.record_video", run_name="__main__", alter_sys=True)
