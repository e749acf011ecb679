"""Write the documentation site's per-env pages (``docs/envs/``) from the registered specs.

Each page says what a user of the env needs, read off the env itself: how to make it
(single and native vector), its spec (entry points, horizon, ``reward_threshold``,
registered kwargs), the action and the observation entry by entry with their units, the
task's reward (its docstring), and the control step and episode length.

    python scripts/env_pages.py            # (re)write docs/envs/
    python scripts/env_pages.py --check    # exit 1 if a page is not what the envs say

``tests/test_docs.py`` runs the check, so the pages cannot drift from the code.
"""

from __future__ import annotations

import argparse
import dataclasses
import inspect
import json
import re
import sys
from pathlib import Path

import gymnasium as gym

import duck_env
from duck_env.envs.options import option_help
from duck_env.tasks import Task
from duck_env.vehicle.config import DuckConfig

DOCS = Path(__file__).resolve().parents[1] / "docs"
PAGES = DOCS / "envs"
TASK_THRESHOLD = ("the lowest return at which every in-training evaluation (8 episodes) of "
                  "the benchmark's PPO runs on {task} passed the success test in ≥ 90 % of "
                  "its episodes ({value:.1f}, rounded up; [benchmark/](../benchmark/"
                  "summary.md), `return_for_success`): a gait evaluating at or above it "
                  "has solved the task, but most passing evaluations returned less "
                  "({passing_below} of the {passing} that passed), since the return does "
                  "not rank gaits by success{onboard}")
THRESHOLD_NOTE = {
    duck_env.ENV_ID_V1: "the return of a 30-s episode at 1.5 × the paper's drive (8.625 m), "
                        "read off the multi-seed benchmark ([training.md](../training.md))",
    duck_env.ENV_ID_V2: "the return of a 30-s episode at 1.5 × the paper's drive on the v2 "
                        "vehicle (9.24 m), read off its multi-seed benchmark "
                        "([benchmark_v2/](../benchmark_v2/summary.md))",
    duck_env.ENV_ID_V0: "the return of a 30-s episode at 1.5 × the paper's drive on the v0 "
                        "vehicle (1.868 m), read off its multi-seed benchmark "
                        "([benchmark_v0/](../benchmark_v0/summary.md))",
    duck_env.ONBOARD_ENV_ID: "DuckSwim-v1's: the same reward, read off the true state "
                             "whatever the observation (the return at 1.5 × the paper's "
                             "drive, [training.md](../training.md))",
}


# a task env's threshold comes from the benchmark's runs of its ground-truth env; an
# onboard variant has the same reward (read off the true state), so the same threshold
TASK_THRESHOLD_SOURCE = {
    duck_env.HEADING_ENV_ID: duck_env.HEADING_ENV_ID,
    duck_env.WAYPOINT_ENV_ID: duck_env.WAYPOINT_ENV_ID,
    duck_env.ONBOARD_HEADING_ENV_ID: duck_env.HEADING_ENV_ID,
    duck_env.ONBOARD_WAYPOINT_ENV_ID: duck_env.WAYPOINT_ENV_ID,
}


def threshold_note(env_id: str) -> str:
    """How ``env_id``'s ``reward_threshold`` was set: a forward env's note, or a task
    env's, read off the committed benchmark's ``summary.json``."""
    source = TASK_THRESHOLD_SOURCE.get(env_id)
    if source is None:
        return THRESHOLD_NOTE.get(env_id, "")
    summary = json.loads((DOCS / "benchmark" / "summary.json").read_text())
    group = next(item for item in summary.values()
                 if item["env_id"] == source and "return_for_success" in item)
    fit = group["return_for_success"]
    passing = fit["evaluations_at_or_above"] + fit["passing_below"]
    onboard = ("" if source == env_id else
               f"; {source.split('/')[-1]}'s, whose reward this env shares (read off the "
               f"true state whatever the observation)")
    return TASK_THRESHOLD.format(task=source.split("/")[-1], value=fit["value"],
                                 passing_below=fit["passing_below"], passing=passing,
                                 onboard=onboard)


def page_name(env_id: str) -> str:
    return env_id.split("/")[-1].lower()


def env_page(env_id: str) -> str:
    """The Markdown page of ``env_id``."""
    spec = gym.spec(env_id)
    env = gym.make(env_id)
    raw = env.unwrapped
    task = raw.task
    name = env_id.split("/")[-1]
    lines = [f"# {name}", ""]
    if raw.version.number == 0:
        lines += ["The original vehicle, kept so that its results replay; its defaults are "
                  "not a buildable vehicle ([v0.md](../v0.md)). Use DuckSwim-v1.", ""]
    lines += ["```python", "import gymnasium as gym", "",
              f'env = gym.make("duck_env:{env_id}")',
              "# N vehicles in one process, their hydrodynamics batched in one kernel call",
              f'envs = gym.make_vec("duck_env:{env_id}", num_envs=64, '
              'vectorization_mode="vector_entry_point")', "```", ""]
    threshold = ("none yet (no multi-seed benchmark of this env)"
                 if spec.reward_threshold is None else
                 f"{spec.reward_threshold:g}: {threshold_note(env_id)}")
    kwargs = ", ".join(f"`{k}={v!r}`" for k, v in spec.kwargs.items()) or "none"
    lines += [
        "| | |", "|---|---|",
        f"| entry point | `{spec.entry_point}` |",
        f"| vector entry point | `{spec.vector_entry_point}` |",
        f"| control step | {raw.dt * 1e3:g} ms ({raw.frame_skip} physics substeps of "
        f"{raw.config.timestep * 1e3:g} ms) |",
        f"| episode | {raw.episode_seconds:g} s, `max_episode_steps` "
        f"{spec.max_episode_steps} |",
        f"| `reward_threshold` | {threshold} |",
        f"| registered kwargs | {kwargs} |",
        f"| task | `{type(task).__module__}.{type(task).__name__}` |",
        f"| action | `{env.action_space}`: the left and right servo commands (a fraction "
        "of the stall torque) |",
        f"| observation | `Box` of {env.observation_space.shape[0]} floats (below) |", "",
        "## Observation", "", "| entries | name | what (unit) |", "|---|---|---|"]
    for key, where in raw.observation_structure.items():
        lines.append(f"| {where.start}-{where.stop - 1} | `{key}` | "
                     f"{raw.observation_units[key]} |")
    start = max(where.stop for where in raw.observation_structure.values())
    for offset, (key, what) in enumerate(task.observation_entries):
        lines.append(f"| {start + offset} | `{key}` | {what} |")
    lines += ["", "## Arguments", "",
              f"`gym.make(\"duck_env:{env_id}\", **options)` takes these options "
              "(`duck_env.envs.options.EnvOptions`); the native vector env takes them too, "
              "with `num_envs`, `num_threads` and `autoreset_mode`. Anything else raises "
              "`TypeError`, a value out of range `ValueError` naming it.", "",
              "| option | here | what |", "|---|---|---|"]
    help_text = option_help()
    for field in dataclasses.fields(raw.options):
        if field.name in raw.version.options:
            value = _shown(getattr(raw.options, field.name))
            lines.append(f"| `{field.name}` | {value} | {_markdown(help_text[field.name])} |")
    lines += ["", "## Reward and termination", "",
              inspect.cleandoc(type(task).__doc__ or ""), "",
              "A simulation that diverges terminates the episode with "
              '`info["diverged"]` set; the episode is truncated at its time limit.', ""]
    env.close()
    return "\n".join(lines)


def _shown(value: object) -> str:
    """An option's value as a table cell (a vehicle or task by its type, not its repr)."""
    if isinstance(value, DuckConfig):
        named = {"`DuckConfig()`": DuckConfig(), "`DuckConfig.v0()`": DuckConfig.v0(),
                 "`DuckConfig.v2()`": DuckConfig.v2()}
        return next((name for name, config in named.items() if value == config),
                    "a `DuckConfig`")
    if isinstance(value, Task):
        return f"`{type(value).__name__}()`"
    return f"`{value!r}`"


def _markdown(text: str) -> str:
    """A docstring's reST roles and literals as Markdown."""
    text = re.sub(r":\w+:`~?([\w.]+)`", lambda m: f"`{m.group(1).split('.')[-1]}`", text)
    return text.replace("``", "`").replace("|", "\\|")


def index_page() -> str:
    lines = ["# The environments", "",
             "Every env is registered on `import duck_env` (or `gym.make(\"duck_env:...\")`) "
             "with a native vector env. These pages are written from the envs by "
             "`python scripts/env_pages.py`.", "", "```{toctree}", ":maxdepth: 1", ""]
    lines += [page_name(env_id) for env_id in duck_env.ENV_IDS]
    return "\n".join([*lines, "```", ""])


def pages() -> dict[Path, str]:
    out = {PAGES / "index.md": index_page()}
    for env_id in duck_env.ENV_IDS:
        out[PAGES / f"{page_name(env_id)}.md"] = env_page(env_id)
    return out


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__,
                                     formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--check", action="store_true",
                        help="only compare the committed pages with the envs")
    args = parser.parse_args(argv)
    stale = []
    for path, text in pages().items():
        if args.check:
            if not path.exists() or path.read_text() != text:
                stale.append(path)
        else:
            path.parent.mkdir(parents=True, exist_ok=True)
            path.write_text(text)
    if stale:
        print("out of date (run python scripts/env_pages.py): "
              + ", ".join(str(p) for p in stale), file=sys.stderr)
        return 1
    return 0


if __name__ == "__main__":
    sys.exit(main())
