"""Regenerate every figure and table of the README and docs/ from the committed gaits.

    python scripts/make_docs.py                 # everything but the slow benchmarks
    python scripts/make_docs.py --benchmarks    # also benchmark.py and soak.py (~15 min)
    python scripts/make_docs.py --only tasks    # one group

Runs, in order, the commands the docs name beside their numbers, shows progress, saves
each command's output in ``results/make_docs/<name>.txt`` (the figures the docs quote are
there) and copies the figures the docs show into ``docs/``. Nothing is trained: the gaits
are the committed ones (``agents/pretrained``), and the numbers of seeded evaluations are
reproduced exactly; the benchmark figures depend on the machine.
"""

from __future__ import annotations

import argparse
import os
import shutil
import subprocess
import sys
import time
from pathlib import Path

from tqdm import tqdm

ROOT = Path(__file__).resolve().parents[1]
GAIT = "agents/pretrained/ppo_duckswim_v1"
ENERGY = "agents/pretrained/ppo_duckswim_v1_energy"
RANDOMIZED = "agents/pretrained/ppo_duckswim_v1_randomized"
HEADING_RANDOMIZED = "agents/pretrained/ppo_duckheading_v1_randomized"
PY = sys.executable

# (group, name, command, {produced file: docs file to copy it to})
STEPS: list[tuple[str, str, list[str], dict[str, str]]] = [
    ("gaits", "evaluate", ["duck-evaluate", "--periods", "2", "1", "--model", GAIT, "--model",
                           ENERGY, "--episodes", "10", "--out", "results/eval"],
     {"results/eval/comparison.png": "docs/gait_comparison.png"}),
    ("gaits", "tradeoff", [PY, "scripts/plot_tradeoff.py", "results/eval/results.json",
                           "--out", "docs/distance_vs_cot.png"], {}),
    ("gaits", "describe_gait", [PY, "scripts/describe_gait.py", GAIT, ENERGY], {}),
    ("gaits", "check_vehicle", [PY, "scripts/check_vehicle.py", "--model", GAIT, "--model",
                                ENERGY], {}),
    ("gaits", "convergence", [PY, "scripts/convergence_study.py", "--model", GAIT], {}),
    ("gaits", "learning_curve", [PY, "-c", "print('copied')"],
     {f"{GAIT}/learning_curve.png": "docs/learning_curve.png"}),
    ("paper", "reproduce_paper", [PY, "scripts/reproduce_paper.py", "--docs-figure",
                                  "docs/paper_t0_1s.png"], {}),
    ("paper", "render_frame", [PY, "scripts/render_frame.py", "--out", "docs/vehicle.png"], {}),
    ("tasks", "heading", [PY, "scripts/evaluate_tasks.py", "--env-id",
                          "duck_env/DuckHeading-v1", "--model",
                          "agents/pretrained/ppo_duckheading_v1", "--episodes", "20", "--out",
                          "results/heading"],
     {"results/heading/paths.png": "docs/heading_paths.png"}),
    ("tasks", "waypoint", [PY, "scripts/evaluate_tasks.py", "--env-id",
                           "duck_env/DuckWaypoint-v1", "--model",
                           "agents/pretrained/ppo_duckwaypoint_v1", "--episodes", "20",
                           "--out", "results/waypoint"],
     {"results/waypoint/paths.png": "docs/waypoint_paths.png"}),
    ("tasks", "heading_randomized", [PY, "scripts/evaluate_tasks.py", "--env-id",
                                     "duck_env/DuckHeading-v1", "--model",
                                     "agents/pretrained/ppo_duckheading_v1", "--model",
                                     HEADING_RANDOMIZED, "--episodes", "20", "--randomize",
                                     "--out", "results/heading_randomized"], {}),
    ("tasks", "heading_randomized_gait", [PY, "scripts/evaluate_tasks.py", "--env-id",
                                          "duck_env/DuckHeading-v1", "--model",
                                          HEADING_RANDOMIZED, "--episodes", "20", "--out",
                                          "results/heading_randomized_gait"], {}),
    ("tasks", "waypoint_randomized", [PY, "scripts/evaluate_tasks.py", "--env-id",
                                      "duck_env/DuckWaypoint-v1", "--model",
                                      "agents/pretrained/ppo_duckwaypoint_v1", "--episodes",
                                      "20", "--randomize", "--out",
                                      "results/waypoint_randomized"], {}),
    ("tasks", "randomized_water", ["duck-evaluate", "--policy", "baseline:period=1,amplitude=60",
                                   "--model", GAIT, "--model", RANDOMIZED, "--episodes", "20",
                                   "--env", "randomize=true", "--out",
                                   "results/rand_randomized"], {}),
    ("tasks", "nominal_water", ["duck-evaluate", "--policy", "baseline:period=1,amplitude=60",
                                "--model", GAIT, "--model", RANDOMIZED, "--episodes", "20",
                                "--out", "results/rand_nominal"], {}),
    ("benchmarks", "benchmark", [PY, "scripts/benchmark.py", "--repeats", "3", "--steps",
                                 "6000", "--vector", "1", "16", "64", "--ppo-steps", "20480",
                                 "--json", "results/benchmark.json", "--markdown",
                                 "results/benchmark.md"], {}),
    ("benchmarks", "soak", [PY, "scripts/soak.py", "--steps", "1000000", "--num-envs", "64",
                            "--json", "results/soak.json"], {}),
]


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__,
                                     formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--benchmarks", action="store_true", help="also the slow benchmarks")
    parser.add_argument("--only", choices=sorted({s[0] for s in STEPS}), default=None)
    args = parser.parse_args(argv)
    steps = [s for s in STEPS if (args.only is None or s[0] == args.only)
             and (s[0] != "benchmarks" or args.benchmarks or args.only == "benchmarks")]
    logs = ROOT / "results" / "make_docs"
    logs.mkdir(parents=True, exist_ok=True)
    failed = []
    for _group, name, command, copies in tqdm(steps, desc="make_docs", unit="command"):
        start = time.perf_counter()
        env = {"MUJOCO_GL": "egl"} if name == "render_frame" else {}
        result = subprocess.run(command, cwd=ROOT, capture_output=True, text=True,
                                env={**os.environ, **env})
        (logs / f"{name}.txt").write_text(
            f"$ {' '.join(command)}\n# {time.perf_counter() - start:.0f} s, exit "
            f"{result.returncode}\n{result.stdout}\n{result.stderr[-5000:]}")
        if result.returncode != 0:
            failed.append(name)
            continue
        for produced, target in copies.items():
            shutil.copy2(ROOT / produced, ROOT / target)
    print(f"outputs in {logs}" + (f"; FAILED: {failed}" if failed else ""))
    return 1 if failed else 0


if __name__ == "__main__":
    raise SystemExit(main())
