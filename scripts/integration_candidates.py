"""Candidate fixes for the servo's harshest strokes' slow convergence, measured (issue 22
item 4).

    python scripts/integration_candidates.py [--seconds 30]

The stress strokes (:data:`agents.paper.convergence.STRESS_STROKES`) on the default
vehicle, on the NumPy reference path, at the default physics step and at half of it, with
one change to the integration at a time:

* ``as released``: MuJoCo's implicitfast step with the water's damping linearized in it
  (backward Euler, θ = 1); the row the convergence table of docs/physics.md reports;
* ``trapezoidal back-EMF``: the servo's velocity term τ_s/ω0 taken at θ = ½ (the shaft's
  inertia lowered by ½h·τ_s/ω0 before MuJoCo adds h·τ_s/ω0 while the drive was within its
  current limit in the substep before), second-order for that linear damper;
* ``trapezoidal back-EMF and drag``: the water's damping h·D at θ = ½ too (on the default
  vehicle: the patch halves the step the unsteady options' states would advance by);
* ``stop-event substeps (x4)``: every substep in which a fin pair's mean angle would reach
  its bar or buffer within 1.5 of its own travels, while it moves faster than 0.5 rad/s, is
  run as four substeps of a quarter of the step (a second vehicle at h/4, state copied in
  and out): event-aware substeps at the stop impacts, the share of substeps refined is its
  cost.

Prints a Markdown table: each stroke's distance at the default step and its change at
half the step (the 2 % bound), and, for the event substeps, the share refined; then the
same for the paper's drive (t0 = 1 s) and the committed gaits (episodes of the same
length, seed 0, no reset noise) under the candidates that keep the env's own stepping
(the event substeps run outside it). The changes are patches of the NumPy path for the
run, not options of the env.
"""

from __future__ import annotations

import argparse
import contextlib
import dataclasses
from collections.abc import Iterator

import numpy as np
from tqdm import tqdm

from agents.paper.convergence import STRESS_STROKES
from duck_env import DuckConfig, DuckSim
from duck_env.envs.options import CONTROL_STEP
from duck_env.simulation import stepping

CANDIDATES = ("as released", "trapezoidal back-EMF", "trapezoidal back-EMF and drag",
              "stop-event substeps (x4)")
REFINE = 4  # quarter steps in a refined substep
LOOKAHEAD = 1.5  # a substep is refined when a stop is within this many of its travels
MOVING = 0.5  # rad/s: and the pair's mean angle moves faster than this


@contextlib.contextmanager
def _trapezoidal(drag: bool, back_emf: bool) -> Iterator[None]:
    """Patch the NumPy path: the water's damping and/or the servo's back-EMF at θ = ½."""
    loads, apply = stepping.hydrodynamic_loads, stepping.NumpyStepper._apply_loads

    def half_damping_loads(tables, timestep, *args, **kwargs):
        return loads(tables, 0.5 * timestep if drag else timestep, *args, **kwargs)

    def apply_loads(self, active):
        state = apply(self, active)
        if back_emf:
            model, ix = self.model, self.index
            # each shaft's diagonal entry of MuJoCo's CSR inertia data.M: its row's last
            diagonal = model.M_rowadr[ix.shaft_dof] + model.M_rownnz[ix.shaft_dof] - 1
            slope = -model.actuator_biasprm[ix.actuators, 2]  # τ_s/ω0 (N·m·s/rad)
            limit = model.actuator_forcerange[ix.actuators, 1]
            for i in active:
                data = self.datas[i]
                within = np.abs(data.actuator_force[ix.actuators]) < limit
                data.M[diagonal] -= 0.5 * model.opt.timestep * slope * within
        return state

    stepping.hydrodynamic_loads = half_damping_loads
    stepping.NumpyStepper._apply_loads = apply_loads
    try:
        yield
    finally:
        stepping.hydrodynamic_loads, stepping.NumpyStepper._apply_loads = loads, apply


def _near_a_stop(sim: DuckSim) -> bool:
    """A fin pair's mean angle moving fast and within LOOKAHEAD travels of a stop."""
    data, ix, stops = sim.data, sim.index, sim.config.stops
    mean = 0.5 * (data.qpos[ix.fin_a_qpos] + data.qpos[ix.fin_b_qpos])
    speed = 0.5 * (data.qvel[ix.fin_a_dof] + data.qvel[ix.fin_b_dof])
    reach = np.abs(speed) * sim.model.opt.timestep * LOOKAHEAD
    near = (mean + reach >= stops.open_angle) | (mean - reach <= stops.buffer_angle)
    return bool(np.any(near & (np.abs(speed) > MOVING)))


def _copy_state(source, target) -> None:
    """The state (and the servo command, the solver's warm start) of ``source`` MjData
    into ``target``."""
    target.qpos[:], target.qvel[:], target.time = source.qpos, source.qvel, source.time
    target.qacc_warmstart[:], target.ctrl[:] = source.qacc_warmstart, source.ctrl


def stroke_run(name: str, config: DuckConfig, seconds: float,
               event_substeps: bool = False) -> tuple[float, float]:
    """(hull x displacement (m) after ``seconds`` of stroke ``name``, share of substeps
    refined) on the NumPy path; the control step stays :data:`CONTROL_STEP`."""
    sim = DuckSim(config, backend="numpy")
    fine = DuckSim(dataclasses.replace(config, timestep=config.timestep / REFINE),
                   backend="numpy") if event_substeps else None
    policy = STRESS_STROKES[name](CONTROL_STEP)
    substeps = int(round(CONTROL_STEP / config.timestep))
    start, state, refined, total = sim.data.qpos[0], None, 0, 0
    for _ in range(int(round(seconds / CONTROL_STEP))):
        action, state = policy.predict(None, state)
        sim.data.ctrl[sim.index.actuators] = np.clip(action, -1.0, 1.0)
        for _ in range(substeps):
            total += 1
            if fine is not None and _near_a_stop(sim):
                refined += 1
                _copy_state(sim.data, fine.data)
                fine.advance(REFINE)
                _copy_state(fine.data, sim.data)
            else:
                sim.advance(1)
            if not sim.state_is_sane():
                raise RuntimeError(f"{name!r} diverged at timestep {config.timestep}")
    return float(sim.data.qpos[0] - start), refined / total


def measure(candidate: str, name: str, timestep: float, seconds: float) -> tuple[float, float]:
    """:func:`stroke_run` under ``candidate``."""
    config = dataclasses.replace(DuckConfig(), timestep=timestep)
    if candidate == "stop-event substeps (x4)":
        return stroke_run(name, config, seconds, event_substeps=True)
    drag, back_emf = {"as released": (False, False), "trapezoidal back-EMF": (False, True),
                      "trapezoidal back-EMF and drag": (True, True)}[candidate]
    with _trapezoidal(drag, back_emf):
        return stroke_run(name, config, seconds)


def gait_distance(candidate: str, what: str | None, timestep: float,
                  seconds: float = 30.0) -> float:
    """Distance (m) in ``seconds`` of the paper's drive (``what`` None) or the policy
    folder ``what`` on DuckSwim-v1 (NumPy path, no reset noise, seed 0) under
    ``candidate``."""
    import duck_env
    from agents.evaluation.rollouts import rollout
    from agents.policies.loading import load_policy
    from agents.policies.sinusoidal import SinusoidalPolicy

    drag, back_emf = {"as released": (False, False), "trapezoidal back-EMF": (False, True),
                      "trapezoidal back-EMF and drag": (True, True)}[candidate]
    with _trapezoidal(drag, back_emf):
        env = duck_env.make(duck_env.ENV_ID_V1, reset_noise_scale=0.0, backend="numpy",
                            episode_seconds=seconds,
                            config=dataclasses.replace(DuckConfig(), timestep=timestep))
        policy = (SinusoidalPolicy(env, period_s=1.0) if what is None
                  else load_policy(what, env))
        summary, _ = rollout(env, policy, seed=0)
        env.close()
    return summary.distance


def main(argv: list[str] | None = None) -> dict:
    parser = argparse.ArgumentParser(description=__doc__,
                                     formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--seconds", type=float, default=30.0)
    args = parser.parse_args(argv)
    step = DuckConfig().timestep
    jobs = [(c, n, h) for c in CANDIDATES for n in STRESS_STROKES for h in (step, step / 2)]
    results = {job: measure(*job, args.seconds)
               for job in tqdm(jobs, desc="runs", unit="run")}
    print(f"\n{args.seconds:g}-s distance at {1e3 * step:g} ms and its change at half the "
          "step (NumPy path)\n")
    print("| candidate | " + " | ".join(STRESS_STROKES) + " | substeps refined |")
    print("|---|" + "---|" * (len(STRESS_STROKES) + 1))
    for candidate in CANDIDATES:
        cells, shares = [], []
        for name in STRESS_STROKES:
            (full, share), (half, _) = results[candidate, name, step], results[
                candidate, name, step / 2]
            cells.append(f"{full:.3f} m, {100 * (half / full - 1):+.2f} %")
            shares.append(share)
        refined = (f"{100 * min(shares):.0f}-{100 * max(shares):.0f} %"
                   if candidate.startswith("stop-event") else "")
        print(f"| {candidate} | " + " | ".join(cells) + f" | {refined} |")

    from agents.uncertainty.study import GAITS

    runs = [("the paper's drive, t0 = 1 s", None)] + [(label, str(f)) for label, f in GAITS]
    kept = CANDIDATES[:3]
    jobs = [(c, label, what, h) for c in kept for label, what in runs
            for h in (step, step / 2)]
    gaits = {(c, label, h): gait_distance(c, what, h, args.seconds)
             for c, label, what, h in tqdm(jobs, desc="gaits", unit="run")}
    print("\n| candidate | " + " | ".join(label for label, _ in runs) + " |")
    print("|---|" + "---|" * len(runs))
    for candidate in kept:
        cells = []
        for label, _ in runs:
            full, half = gaits[candidate, label, step], gaits[candidate, label, step / 2]
            cells.append(f"{full:.3f} m, {100 * (half / full - 1):+.2f} %")
        print(f"| {candidate} | " + " | ".join(cells) + " |")
    return {"strokes": results, "gaits": gaits}


if __name__ == "__main__":
    main()
