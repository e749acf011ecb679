"""The compiled substep kernel against the NumPy reference, and its build and threading.

Both steppers of :mod:`duck_env.simulation.stepping` run mj_step1 -> water loads -> mj_factorM ->
mj_step2 and must agree to rounding; each must be deterministic whatever the batch size
and thread count; the kernel must build, cache and fall back as :mod:`duck_env.physics.kernel`
documents, and survive a fork of a process whose worker pool is running.
"""

from __future__ import annotations

import ctypes
import multiprocessing
import os
import queue
import re
import sys
import warnings
from dataclasses import fields, replace
from pathlib import Path

import gymnasium as gym
import mujoco
import numpy as np
import pytest
from conftest import ENV_ID

from duck_env import DuckConfig, DuckSim, SimulationDiverged
from duck_env.envs.duck_swim_vector import DuckSwimV1VectorEnv
from duck_env.physics import abi, kernel
from duck_env.physics.records import StepOutputs
from duck_env.simulation.batch import BatchDuckSim
from duck_env.vehicle import parameters
from duck_env.vehicle.parameters import SimParameters

pytestmark = pytest.mark.skipif(sys.platform == "win32",
                                reason="duck_env.physics.kernel does not build the kernel "
                                       "on Windows")

BACKENDS = ("numpy", "c")
LOAD_RTOL = 1e-12  # one substep: NumPy and C differ only in summation order
OBS_ATOL = 1e-9  # 30-s episode (measured: ~1e-11)
OUTPUT_FIELDS = [f.name for f in fields(StepOutputs)]
HYDRO_RECORDS = ("jacobian", "drag", "buoyancy", "added_mass_bias", "added_mass_scale")
V0 = DuckConfig.v0()
CONFIGS = {
    "default": DuckConfig(),  # v1: the plate model of the fins, the clamped servo
    "v0": V0,
    "v0_fin_lift": replace(V0, mechanism=replace(V0.mechanism, fin_lift_slope=3.5)),
    "hull_fixed": DuckConfig(hull_fixed=True),
    # the unsteady option: circulation from the normal velocity at the 3/4 chord
    "rotational_circulation": DuckConfig(mechanism=replace(
        DuckConfig().mechanism, fin_rotational_circulation=True)),
    # and the wake's lag (Wagner), both on
    "wagner_lag": DuckConfig(mechanism=replace(
        DuckConfig().mechanism, fin_wagner_lag=True, fin_rotational_circulation=True)),
}


def random_state(sim: DuckSim, rng: np.random.Generator,
                 at_stops: bool = False) -> tuple[np.ndarray, np.ndarray]:
    """A physically reasonable (qpos, qvel): hull displaced and arbitrarily oriented,
    shafts swung, fins anywhere between their stops (``at_stops``: the left pair pressed
    a little into the buffer block, the right one into the limit bar), speeds of a few
    m/s or rad/s."""
    ix, stops = sim.index, sim.config.stops
    qpos = sim.rest_qpos()
    if ix.hull_free:
        qpos[:3] += rng.uniform(-0.3, 0.3, 3)
        quat = rng.normal(size=4)
        qpos[3:7] = quat / np.linalg.norm(quat)
    qpos[ix.shaft_qpos] += rng.uniform(-1.2, 1.2, 2)
    qvel = rng.uniform(-3.0, 3.0, sim.model.nv)
    fins = rng.uniform(stops.buffer_angle, stops.open_angle, 2)
    if at_stops:
        into = np.array([-1.0, 1.0])  # left: closing into the buffer; right: opening
        fins = np.array([stops.buffer_angle, stops.open_angle]) + into * rng.uniform(0.01, 0.03)
        qvel[ix.fin_a_dof] = qvel[ix.fin_b_dof] = into * rng.uniform(0.5, 3.0, 2)
        qvel[ix.shaft_dof] *= 0.1  # a fast shaft would fling the fins off their stops
    qpos[ix.fin_a_qpos] = fins
    qpos[ix.fin_b_qpos] = fins + rng.uniform(-0.02, 0.02, 2)  # strain the gear coupling
    return qpos, qvel


def assert_rel_close(actual, desired, rtol: float, name: str) -> None:
    """max |actual - desired| <= rtol * max |desired| (exact equality for all-zero arrays)."""
    actual, desired = np.asarray(actual, dtype=float), np.asarray(desired, dtype=float)
    assert actual.shape == desired.shape, name
    assert np.isfinite(actual).all() and np.isfinite(desired).all(), name
    error = np.abs(actual - desired).max(initial=0.0)
    scale = np.abs(desired).max(initial=0.0)
    assert error <= rtol * scale, f"{name}: max error {error:.3g} vs scale {scale:.3g}"


def threads_used(stepper) -> int:
    """Threads the kernel runs a call of ``stepper`` on (a snapshot-only call, nsub = 0)."""
    ids = stepper._all
    return stepper._lib.duck_advance(
        stepper._tables_of, stepper._models_of, stepper._datas,
        abi.pointer(ids, ctypes.POINTER(ctypes.c_int)), len(ids), 0, stepper.num_threads,
        1, None, ctypes.byref(stepper._outputs))


@pytest.fixture
def fresh_library():
    """Forget the loaded kernel (and the fallback warning) before and after the test, so
    the test builds under its own environment and later tests load the normal kernel."""
    kernel.load_library.cache_clear()
    kernel._warn_fallback.cache_clear()
    try:
        yield
    finally:
        kernel.load_library.cache_clear()
        kernel._warn_fallback.cache_clear()


# Equivalence of the two backends ------------------------------------------------------

# a parameter-channel row unlike the default in every column: current, density ratio,
# drag, added-mass, supply-voltage and fin-mass scales
MOVING_WATER = SimParameters(current=(0.3, -0.2, 0.1), density_ratio=1.03, drag_scale=1.3,
                             added_mass_scale=0.8, supply_voltage=0.9, fin_mass_scale=1.4).row()


@pytest.mark.parametrize("water", ["still", "moving"])
@pytest.mark.parametrize("name", CONFIGS)
def test_one_substep_matches_numpy_reference(name, water):
    """Law: from the same random state (any hull orientation, speeds of a few m/s and
    rad/s, stops engaged or not) one substep of the C kernel equals the NumPy reference to
    a relative 1e-12 of each array's largest entry: the water loads (qfrc_applied), the
    modified joint-space inertia data.M and its factor qLD, the resulting qacc, qpos, qvel
    and constraint forces, and every per-simulation record (Jacobians, drag, buoyancy,
    added-mass bias, fin thrust, hull drag, stop torques, power); counters exactly. Also
    with a current and every coefficient scale of the parameter channel set."""
    config = CONFIGS[name]
    sims = {backend: DuckSim(config, backend=backend) for backend in BACKENDS}
    if water == "moving":
        for sim in sims.values():
            sim.stepper.parameters[0] = MOVING_WATER
    assert {b: s.backend for b, s in sims.items()} == {b: b for b in BACKENDS}
    ref, comp = sims["numpy"], sims["c"]
    rng = np.random.default_rng(list(CONFIGS).index(name))
    engaged = np.zeros(6, dtype=bool)  # which stop torques were compared while non-zero
    for trial in range(6):
        at_stops = trial % 2 == 1
        qpos, qvel = random_state(ref, rng, at_stops)
        ctrl = rng.uniform(-1, 1, 2) * (0.1 if at_stops else 1.0)
        for sim in sims.values():
            sim.reset(qpos, qvel)
            sim.data.ctrl[:] = ctrl
            sim.step()
        for field in ("qfrc_applied", "M", "qLD", "qacc", "qpos", "qvel", "qfrc_constraint",
                      "actuator_force"):
            assert_rel_close(getattr(comp.data, field), getattr(ref.data, field), LOAD_RTOL,
                             f"{name}[{trial}] data.{field}")
        assert comp.data.time == ref.data.time
        out_c, out_n = comp.stepper.outputs, ref.stepper.outputs
        for field in OUTPUT_FIELDS:
            if field in ("completed", "diverged"):
                assert np.array_equal(getattr(out_c, field), getattr(out_n, field)), field
            else:
                assert_rel_close(getattr(out_c, field), getattr(out_n, field), LOAD_RTOL,
                                 f"{name}[{trial}] outputs.{field}")
        assert out_c.completed[0] == 1 and out_c.status[0] == 0
        assert np.abs(out_n.fin_force).max() > 0 and np.abs(out_n.drag).max() > 0
        engaged |= out_n.stop[0] > 0
    assert engaged[1] and engaged[2], f"right bar / left buffer never engaged: {engaged}"


@pytest.mark.parametrize("backend", BACKENDS)
def test_without_hydrodynamics_both_backends_are_plain_mj_step(backend):
    """Contract: hydrodynamics=False is plain MuJoCo on either backend, bit for bit equal
    to mujoco.mj_step from the same state and controls."""
    import mujoco

    rng = np.random.default_rng(5)
    sim = DuckSim(hydrodynamics=False, backend=backend)
    assert sim.backend == backend
    qpos, qvel = random_state(sim, rng)
    sim.reset(qpos, qvel)
    plain = mujoco.MjData(sim.model)
    plain.qpos[:], plain.qvel[:] = qpos, qvel
    mujoco.mj_forward(sim.model, plain)
    for _ in range(20):
        sim.data.ctrl[:] = plain.ctrl[:] = rng.uniform(-1, 1, 2)
        sim.advance(3)
        for _ in range(3):
            mujoco.mj_step(sim.model, plain)
    for field in ("qpos", "qvel", "qacc", "time"):
        assert np.array_equal(getattr(sim.data, field), getattr(plain, field)), field
    assert not sim.stepper.outputs.fin_force.any() and sim.last_hydro is None


def test_episode_trajectories_agree():
    """Law: a whole 30-s DuckSwim-v0 episode under the same seed and a deterministic
    open-loop sinusoidal drive gives, on the NumPy and C backends, observations within
    1e-9 absolute at every step (measured ~1e-11), the same step count and truncation,
    x_position within 1e-9 m, and fin force, power, stop torque and hull drag within a
    relative 1e-9 of their largest value over the episode."""
    runs = {}
    for backend in BACKENDS:
        env = gym.make(ENV_ID, backend=backend)
        assert env.unwrapped.sim.backend == backend
        obs, _ = env.reset(seed=3)
        observations, infos, k = [obs], [], 0
        while True:
            t = k * env.unwrapped.dt
            action = 0.8 * np.sin(2 * np.pi * t / 1.0 + np.array([0.0, 0.3]))
            obs, _, terminated, truncated, info = env.step(action)
            observations.append(obs)
            infos.append(info)
            k += 1
            if terminated or truncated:
                break
        env.close()
        runs[backend] = np.array(observations), infos, terminated, truncated
    (obs_n, info_n, term_n, trunc_n), (obs_c, info_c, term_c, trunc_c) = runs.values()
    assert (term_n, trunc_n) == (term_c, trunc_c) == (False, True)
    assert obs_n.shape == obs_c.shape == (1501, 18)
    error = np.abs(obs_c - obs_n).max(axis=1)
    assert (error <= OBS_ATOL).all(), f"first step over: {np.argmax(error > OBS_ATOL)}"
    assert abs(info_c[-1]["x_position"] - info_n[-1]["x_position"]) <= OBS_ATOL
    assert info_c[-1]["time"] == info_n[-1]["time"]
    for key in ("fin_thrust", "power", "stop_torque", "hull_drag", "x_position", "shaft_torque"):
        assert_rel_close([i[key] for i in info_c], [i[key] for i in info_n], 1e-9, key)


# Determinism: batch size and thread count ----------------------------------------------

@pytest.mark.parametrize("backend", BACKENDS)
def test_batch_bitwise_independent_of_threads_and_equal_to_single_sims(backend):
    """Determinism: 5 simulations from different random states, with random controls for
    50 control steps of 4 substeps (every third advancing only a random subset), give
    bitwise identical records and MjData on 1, 2 and 3 threads, and sim i of the batch
    equals a single DuckSim of the same backend stepped the same way, bit for bit."""
    n, rng = 5, np.random.default_rng(11)
    batches = {k: BatchDuckSim(None, n, num_threads=k, backend=backend) for k in (1, 2, 3)}
    singles = [DuckSim(backend=backend) for _ in range(n)]
    assert {b.backend for b in batches.values()} | {s.backend for s in singles} == {backend}
    if backend == "c":  # else the threads would never have been exercised
        assert threads_used(batches[1].stepper) == 1
        assert threads_used(batches[2].stepper) >= 2 and threads_used(batches[3].stepper) >= 3
    states = [random_state(singles[0], rng) for _ in range(n)]
    for i, (qpos, qvel) in enumerate(states):
        singles[i].reset(qpos, qvel)
        for batch in batches.values():
            batch.reset(i, qpos, qvel)
    for step in range(50):
        ctrl = rng.uniform(-1, 1, (n, 2))
        ids = None if step % 3 else np.sort(rng.choice(n, 3, replace=False))
        for batch in batches.values():
            batch.advance(ids, 4, ctrl)
        for i, sim in enumerate(singles):
            if ids is None or i in ids:
                sim.data.ctrl[:] = ctrl[i]
                sim.advance(4)
    reference = batches[1]
    assert not reference.outputs.status.any() and reference.hydro_fresh.all()
    for field in OUTPUT_FIELDS:
        expected = getattr(reference.outputs, field)
        for k, batch in batches.items():
            assert np.array_equal(getattr(batch.outputs, field), expected), (k, field)
        single = np.stack([getattr(sim.stepper.outputs, field)[0] for sim in singles])
        assert np.array_equal(single, expected), ("single", field)
    for i in range(n):
        for field in ("qpos", "qvel", "qacc", "qfrc_applied", "M", "time"):
            expected = getattr(singles[i].data, field)
            for k, batch in batches.items():
                assert np.array_equal(getattr(batch.datas[i], field), expected), (k, i, field)


def test_num_threads_caps_threads_after_a_larger_pool():
    """Threading contract: num_threads is an upper bound even after a batch with more
    threads has grown the worker pool."""
    big = BatchDuckSim(None, 6, num_threads=4, backend="c")
    assert threads_used(big.stepper) == 4
    small = BatchDuckSim(None, 6, num_threads=2, backend="c")
    assert threads_used(small.stepper) == 2


@pytest.mark.parametrize("backend", BACKENDS)
@pytest.mark.parametrize("bad", [[2], [-1], [0, 5]])
def test_out_of_range_ids_raise(backend, bad):
    """Input contract: simulation ids outside [0, N) raise IndexError naming the range
    on both backends (the kernel would otherwise read past its arrays)."""
    batch = BatchDuckSim(None, 2, backend=backend)
    with pytest.raises(IndexError, match=r"\[0, 1\]"):
        batch.advance(np.array(bad), 1)


# Divergence ----------------------------------------------------------------------------

def test_divergence_flagged_at_same_substep_and_then_frozen():
    """Divergence contract: in a batch where simulations blow up at different substeps
    of an 8-substep call (an injected 1e6 rad/s, or heave/roll speeds of 200-350 that the
    explicit terms cannot hold), both backends flag the same simulations with the same
    completed-substep counts and clock, and record the same hydrodynamic state of the
    diverging substep; the healthy one completes all 8. A diverged simulation is then not
    stepped at all (MjData and records unchanged, 0 substeps, 0 power, no fin force)
    while the healthy one keeps going; it is frozen in the state its failing substep
    started from, so its records stay finite."""
    injected = [(None, 0.0), (6, 1e6), (2, 200.0), (2, 250.0), (2, 350.0), (5, 200.0)]
    n, nsub = len(injected), 8
    # the injected speeds were sized for v0's 5-ms step
    batches = {"numpy": BatchDuckSim(V0, n, backend="numpy"),
               "c": BatchDuckSim(V0, n, num_threads=3, backend="c")}
    for batch in batches.values():
        for i, (dof, speed) in enumerate(injected):
            qvel = np.zeros(batch.model.nv)
            if dof is not None:
                qvel[dof] = speed
            batch.reset(i, None, qvel)
        batch.advance(None, nsub, np.zeros((n, 2)))
    ref, comp = batches["numpy"].outputs, batches["c"].outputs
    assert ref.status.tolist() == [0, 1, 1, 1, 1, 1]
    assert np.array_equal(comp.status, ref.status)
    assert np.array_equal(comp.completed, ref.completed)
    assert np.array_equal(comp.time, ref.time)
    assert ref.completed[0] == nsub and ref.completed[1] == 0
    assert ((ref.completed[1:] > 0) & (ref.completed[1:] < nsub)).any(), \
        "no simulation diverged mid-call"
    # both record the loads of the diverging substep (its start state was still sane);
    # rounding grows over a few substeps at hundreds of m/s, hence the looser bound
    for field in HYDRO_RECORDS:
        assert_rel_close(getattr(comp, field)[1], getattr(ref, field)[1], LOAD_RTOL, field)
        for i in range(2, n):
            assert_rel_close(getattr(comp, field)[i], getattr(ref, field)[i], 1e-6, field)
    assert np.abs(ref.drag[1]).max() > 1e6  # the 1e6 rad/s shaft's, not a stale record
    for name, batch in batches.items():
        out = batch.outputs
        assert not batch.hydro_fresh[1:].any() and batch.hydro_fresh[0], name
        assert not out.fin_force[1:].any() and not out.hull_drag[1:].any(), name
        frozen = [(d.qpos.copy(), d.qvel.copy(), d.time) for d in batch.datas]
        records = {field: getattr(out, field)[1:].copy() for field in HYDRO_RECORDS}
        healthy_time = out.time[0]
        batch.advance(None, nsub, np.ones((n, 2)))
        assert out.completed.tolist() == [nsub] + [0] * (n - 1), name
        assert out.time[0] == pytest.approx(healthy_time + nsub * batch.config.timestep)
        assert not out.power_sum[1:].any(), name
        for field, before in records.items():
            assert np.array_equal(getattr(out, field)[1:], before), (name, field)
        for i in range(1, n):
            qpos, qvel, time = frozen[i]
            data = batch.datas[i]
            assert data.time == time and out.time[i] == time, (name, i)
            assert np.array_equal(data.qpos, qpos), (name, i)
            assert np.array_equal(data.qvel, qvel), (name, i)
            # frozen in the last state a substep started from: finite records
            assert np.isfinite(out.qpos[i]).all() and np.isfinite(out.xmat[i]).all()
            assert np.isfinite(out.stop[i]).all() and np.isfinite(out.actuator_force[i]).all()


@pytest.mark.parametrize("backend", BACKENDS)
def test_duck_sim_step_raises_on_divergence(backend):
    """Divergence contract of DuckSim.step: on either backend an injected 1e6 rad/s shaft
    speed raises SimulationDiverged at t = one step, again on the next call without
    advancing the clock, with no hydrodynamic state to report; a reset recovers."""
    sim = DuckSim(backend=backend)
    assert sim.backend == backend
    qvel = np.zeros(sim.model.nv)
    qvel[6] = 1e6
    sim.reset(None, qvel)
    h = sim.config.timestep
    with pytest.raises(SimulationDiverged, match=r"diverged in the substep from t = 0.0000 s"):
        sim.step()
    with pytest.raises(SimulationDiverged, match=r"diverged in the substep from t = 0.0000 s"):
        sim.step()
    # frozen in the state the failing substep started from, clock included
    assert sim.data.time == 0.0 and sim.last_hydro is None
    assert sim.data.qvel[6] == 1e6 and np.isfinite(sim.data.qpos).all()
    assert h > 0
    assert sim.advance(4)[0] == 0
    sim.reset()
    sim.step()
    assert sim.state_is_sane() and sim.last_hydro is not None


# Build, cache and fallback -------------------------------------------------------------

@pytest.mark.parametrize("compiler", ["/nonexistent-compiler", "false", "true"])
def test_unbuildable_kernel_falls_back_or_raises(compiler, monkeypatch, tmp_path,
                                                 fresh_library):
    """Fallback contract: with a compiler that is missing, fails, or exits 0 without
    writing a library, backend "auto" gives
    "numpy" with a KernelFallbackWarning naming the compiler, and simulations, batches
    and envs built on "auto" run on NumPy; backend "c" raises KernelUnavailable naming
    the compiler; the failed build leaves nothing in the cache folder."""
    monkeypatch.setenv("CC", compiler)
    monkeypatch.setenv("DUCK_ENV_CACHE", str(tmp_path))
    with pytest.warns(kernel.KernelFallbackWarning,
                      match="compiled kernel unavailable.*NumPy") as record:
        assert kernel.resolve_backend("auto") == "numpy"
    assert compiler in str(record[0].message)
    for make in (kernel.resolve_backend, DuckSim):
        with pytest.raises(kernel.KernelUnavailable, match=re.escape(compiler)):
            make(backend="c")
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", kernel.KernelFallbackWarning)
        sim = DuckSim(backend="auto")
        batch = BatchDuckSim(None, 2, num_threads=2, backend="auto")
        env = gym.make(ENV_ID, backend="auto")
    assert sim.backend == batch.backend == env.unwrapped.sim.backend == "numpy"
    sim.step()
    batch.advance(None, 2)
    assert batch.outputs.completed.tolist() == [2, 2]
    assert list(tmp_path.iterdir()) == []


@pytest.mark.parametrize("compiler", ["/nonexistent-compiler", "false"])
def test_fallback_warns_once(compiler, monkeypatch, tmp_path, fresh_library):
    """Fallback contract: with the compiler missing or failing, the process tries to
    build once and only the first "auto" resolution warns; later simulations fall back
    silently (a failing compiler's message names a fresh temp folder each time, so
    this also checks the failure itself is remembered)."""
    monkeypatch.setenv("CC", compiler)
    monkeypatch.setenv("DUCK_ENV_CACHE", str(tmp_path))
    with warnings.catch_warnings(record=True) as record:
        warnings.simplefilter("always")
        for _ in range(3):
            assert kernel.resolve_backend("auto") == "numpy"
        assert DuckSim(backend="auto").backend == "numpy"
    fallbacks = [w for w in record if issubclass(w.category, kernel.KernelFallbackWarning)]
    assert len(fallbacks) == 1, [str(w.message) for w in fallbacks]


def test_backend_selection_from_environment(monkeypatch):
    """Contract of DUCK_ENV_BACKEND: it picks the default backend (case and spaces
    ignored), an explicit backend argument overrides it, and an unknown value raises
    ValueError naming the variable and the allowed values."""
    monkeypatch.setenv("DUCK_ENV_BACKEND", " NumPy ")
    assert kernel.resolve_backend() == "numpy" and DuckSim().backend == "numpy"
    assert DuckSim(backend="c").backend == "c"
    assert gym.make(ENV_ID).unwrapped.sim.backend == "numpy"
    monkeypatch.setenv("DUCK_ENV_BACKEND", "c")
    assert kernel.resolve_backend() == "c" and DuckSim().backend == "c"
    monkeypatch.setenv("DUCK_ENV_BACKEND", "")
    assert kernel.backend_setting() == "auto"
    monkeypatch.setenv("DUCK_ENV_BACKEND", "bogus")
    allowed = r".*'auto'.*'c'.*'numpy'.*'bogus'"
    for make in (kernel.resolve_backend, DuckSim, lambda: BatchDuckSim(None, 2),
                 lambda: DuckSwimV1VectorEnv(num_envs=2)):
        with pytest.raises(ValueError, match="DUCK_ENV_BACKEND" + allowed):
            make()
    assert kernel.resolve_backend("numpy") == "numpy"
    with pytest.raises(ValueError, match="backend must be one of"):
        kernel.resolve_backend("fortran")


def test_build_cache_keyed_by_flags(monkeypatch, tmp_path, fresh_library):
    """Build-cache contract: the kernel is compiled into cache_dir() (DUCK_ENV_CACHE), one
    file per optimization flags (DUCK_ENV_CFLAGS), reused rather than rebuilt; a kernel
    built with -O1 steps a simulation within a relative 1e-12 of the default build over
    40 substeps. Without DUCK_ENV_CACHE the folder is $XDG_CACHE_HOME/duck_env."""
    rng = np.random.default_rng(2)
    default = DuckSim(backend="c")  # the normal kernel, loaded before the environment changes
    default_path = Path(default.stepper._lib._name)
    assert default_path.parent == kernel.cache_dir() and default_path.is_file()

    monkeypatch.setenv("DUCK_ENV_CACHE", str(tmp_path))
    assert kernel.cache_dir() == tmp_path
    built = {}
    for flags in ("-O1", "-O0"):
        monkeypatch.setenv("DUCK_ENV_CFLAGS", flags)
        kernel.load_library.cache_clear()
        built[flags] = Path(kernel.load_library()._name)
        assert built[flags].parent == tmp_path and built[flags].is_file()
        assert re.fullmatch(r"duck_kernel-[0-9a-f]{16}\.(so|dylib)", built[flags].name)
    assert built["-O1"].name != built["-O0"].name
    digests = [path.with_name(path.name + ".sha256") for path in built.values()]
    assert sorted(tmp_path.iterdir()) == sorted([*built.values(), *digests])  # no leftovers
    stamp = built["-O0"].stat().st_mtime_ns
    kernel.load_library.cache_clear()
    assert Path(kernel.load_library()._name) == built["-O0"]
    assert built["-O0"].stat().st_mtime_ns == stamp  # loaded, not rebuilt

    monkeypatch.setenv("DUCK_ENV_CFLAGS", "-O1")
    kernel.load_library.cache_clear()
    other = DuckSim(backend="c")
    assert Path(other.stepper._lib._name) == built["-O1"]
    qpos, qvel = random_state(default, rng)
    for sim in (default, other):
        sim.reset(qpos, qvel)
        sim.data.ctrl[:] = [0.7, -0.4]
        sim.advance(40)
    for field in ("qpos", "qvel", "qacc"):
        assert_rel_close(getattr(other.data, field), getattr(default.data, field), LOAD_RTOL,
                         field)
    for field in ("fin_force", "drag", "stop", "power_sum"):
        assert_rel_close(getattr(other.stepper.outputs, field),
                         getattr(default.stepper.outputs, field), LOAD_RTOL, field)

    monkeypatch.delenv("DUCK_ENV_CACHE")
    monkeypatch.setenv("XDG_CACHE_HOME", str(tmp_path / "xdg"))
    assert kernel.cache_dir() == tmp_path / "xdg" / "duck_env"


# Fork safety ---------------------------------------------------------------------------

FORK_SEED, FORK_STEPS = 21, 25


def _vector_rollout() -> np.ndarray:
    """Observations of a 2-env, 2-thread C-backend vector env under fixed actions."""
    env = DuckSwimV1VectorEnv(num_envs=2, num_threads=2, backend="c")
    obs, _ = env.reset(seed=FORK_SEED)
    observations = [obs]
    for k in range(FORK_STEPS):
        action = np.sin(0.3 * k + np.array([[0.0, 0.5], [1.0, 1.5]]))
        observations.append(env.step(action)[0])
    env.close()
    return np.array(observations)


def _child(results) -> None:
    results.put(_vector_rollout())


@pytest.mark.skipif("fork" not in multiprocessing.get_all_start_methods(),
                    reason="the fork start method is unavailable on this platform")
@pytest.mark.filterwarnings("ignore:This process .* is multi-threaded")
def test_forked_child_steps_multithreaded_after_parent_pool_started():
    """Fork safety: after the parent has stepped a 2-thread vector env (its kernel worker
    pool is alive), a child forked from it builds and steps its own 2-thread vector env
    within 60 s, and its observations equal the parent's for the same seed bit for bit."""
    parent = _vector_rollout()
    probe = BatchDuckSim(None, 2, num_threads=2, backend="c")
    assert threads_used(probe.stepper) >= 2  # the parent's pool really exists
    context = multiprocessing.get_context("fork")
    results = context.Queue()
    child = context.Process(target=_child, args=(results,), daemon=True)
    child.start()
    try:
        observations = results.get(timeout=60)
    except queue.Empty:
        observations = None
    child.join(timeout=10)
    if child.is_alive():
        child.kill()
        child.join()
    assert observations is not None, "the forked child hung (worker pool after fork?)"
    assert child.exitcode == 0
    assert np.array_equal(observations, parent)


def _arena_that_overflows_when_stepping() -> tuple[int, int]:
    """(spec.memory in bytes, substeps) at which the NumPy path's MuJoCo raises
    'mj_stackAlloc: out of memory' while stepping against the stops (not at reset)."""
    for memory in (5900, *range(5000, 8000, 100)):
        try:
            sim = DuckSim(spec_hook=lambda spec, m=memory: setattr(spec, "memory", m),
                          backend="numpy")
        except mujoco.FatalError:
            continue  # too small even to reset
        sim.data.ctrl[:] = [1.0, -1.0]
        for substep in range(400):
            try:
                sim.step()
            except mujoco.FatalError:
                return memory, substep + 1
    pytest.skip("no arena size makes this MuJoCo overflow while stepping")


def test_mujoco_error_inside_the_kernel_raises_on_the_installed_mujoco():
    """Error contract, on whatever MuJoCo is installed: a MuJoCo error (mju_error) raised
    inside the kernel's substep loop (injected through the kernel's test hook at the 5th
    substep) raises mujoco.FatalError with its message instead of ending the process,
    flags only that simulation of a batch (the other keeps its records), and a reset
    recovers it."""
    batch = BatchDuckSim(DuckConfig(), 2, backend="c")
    lib = kernel.load_library()
    lib.duck_inject_fault.argtypes = [ctypes.c_long]
    lib.duck_inject_fault(4)
    try:
        with pytest.raises(mujoco.FatalError, match="injected fault"):
            batch.advance(np.array([1]), 16, np.full((2, 2), 0.5))
    finally:
        lib.duck_inject_fault(-1)
    assert batch.outputs.status.tolist() == [0, 2]
    assert batch.outputs.completed[1] == 4
    batch.advance(None, 16, np.full((2, 2), 0.5))  # the flagged one is skipped
    assert batch.outputs.completed.tolist() == [16, 0]
    batch.reset(1)
    batch.advance(None, 16, np.full((2, 2), 0.5))
    assert batch.outputs.completed.tolist() == [16, 16]
    assert not batch.outputs.status.any()


def test_mujoco_error_in_kernel_raises_instead_of_exiting():
    """Error contract: a fatal MuJoCo error inside the kernel (an arena overflow) raises
    mujoco.FatalError with MuJoCo's message instead of ending the process (MuJoCo's
    default handler exits), flags the simulation so it is not stepped again until reset,
    and leaves the Python bindings' own error handling intact; the NumPy path flags and
    raises the same way."""
    memory, substeps = _arena_that_overflows_when_stepping()
    sim = DuckSim(spec_hook=lambda spec: setattr(spec, "memory", memory), backend="c")
    sim.data.ctrl[:] = [1.0, -1.0]
    with pytest.raises(mujoco.FatalError, match="out of memory"):
        for _ in range(substeps):
            sim.step()
    assert sim.stepper.outputs.status[0] == 2
    time = sim.data.time
    with pytest.raises(SimulationDiverged):
        sim.step()  # skipped: still flagged
    assert sim.data.time == time
    sim.reset()
    assert sim.stepper.outputs.status[0] == 0
    sim.step()
    reference = DuckSim(spec_hook=lambda spec: setattr(spec, "memory", memory),
                        backend="numpy")
    reference.data.ctrl[:] = [1.0, -1.0]
    with pytest.raises(mujoco.FatalError, match="out of memory"):
        for _ in range(substeps):
            reference.step()
    assert reference.stepper.outputs.status[0] == 2  # same contract on NumPy


@pytest.mark.parametrize("backend", BACKENDS)
def test_repeated_ids_raise(backend):
    """Input contract: an id listed twice raises ValueError (two kernel threads would
    otherwise step one MjData at once)."""
    batch = BatchDuckSim(None, 2, num_threads=2, backend=backend)
    with pytest.raises(ValueError, match="distinct"):
        batch.advance(np.array([0, 1, 0, 1]), 1)


def test_unwritable_cache_falls_back(monkeypatch, tmp_path, fresh_library):
    """Fallback contract: a cache folder that cannot be created (a path under a regular
    file) makes "auto" fall back to NumPy with the warning, not raise OSError."""
    blocker = tmp_path / "file"
    blocker.write_text("")
    monkeypatch.setenv("DUCK_ENV_CACHE", str(blocker / "cache"))
    with pytest.warns(kernel.KernelFallbackWarning, match="cannot build"):
        assert DuckSim(backend="auto").backend == "numpy"


@pytest.mark.parametrize("backend", BACKENDS)
def test_deepcopy_steps_independently(backend):
    """Copy contract: copy.deepcopy of a DuckSim gives a simulation with its own data
    that continues exactly like the original, without touching it."""
    import copy

    sim = DuckSim(backend=backend)
    sim.data.ctrl[:] = [0.5, -0.5]
    sim.advance(10)
    twin = copy.deepcopy(sim)
    assert twin.data is not sim.data and twin.backend == backend
    twin.advance(10)
    h = sim.config.timestep
    assert sim.data.time == pytest.approx(10 * h) and twin.data.time == pytest.approx(20 * h)
    sim.advance(10)
    assert np.array_equal(sim.data.qpos, twin.data.qpos)
    assert np.array_equal(sim.stepper.outputs.drag, twin.stepper.outputs.drag)


def test_cached_kernel_loads_without_a_compiler(monkeypatch, tmp_path, fresh_library):
    """Cache contract: once built, the kernel loads from the cache even where no compiler
    can be found (the key does not ask the compiler anything)."""
    monkeypatch.setenv("DUCK_ENV_CACHE", str(tmp_path))
    kernel.load_library()
    assert len([p for p in tmp_path.glob("duck_kernel-*") if p.suffix != ".sha256"]) == 1
    kernel.load_library.cache_clear()
    monkeypatch.setenv("PATH", str(tmp_path / "no-such-dir"))
    assert kernel.resolve_backend("c") == "c"


def test_deepcopy_of_a_batch_keeps_its_records_attached():
    """Copy contract: a deep-copied BatchDuckSim (C) reads the records its own stepper
    writes, so the copy's outputs advance with it."""
    import copy

    batch = BatchDuckSim(None, 2, num_threads=2, backend="c")
    batch.advance(None, 5)
    twin = copy.deepcopy(batch)
    assert twin.outputs is twin.stepper.outputs
    twin.advance(None, 5)
    h = batch.config.timestep
    assert twin.outputs.time.tolist() == pytest.approx([10 * h, 10 * h])
    assert batch.outputs.time.tolist() == pytest.approx([5 * h, 5 * h])


def test_pool_runs_each_chunk_once_when_thread_counts_alternate(monkeypatch, tmp_path,
                                                                fresh_library):
    """Threading contract: calls that alternate between 2 and 4 threads over one pool of
    7 workers (workers idle in one call are needed in the next) advance every simulation
    exactly once per substep, as a 1-thread batch does. The kernel is built with a 3-ms
    pause after a worker reads the call ticket (DUCK_TEST_WORKER_DELAY_US), which makes
    a worker that pairs one call's number with another's thread count run a chunk twice
    (it did, before the ticket carried both)."""
    monkeypatch.setenv("DUCK_ENV_CACHE", str(tmp_path))
    monkeypatch.setenv("DUCK_ENV_CFLAGS", "-O2 -DDUCK_TEST_WORKER_DELAY_US=3000")
    make = lambda k: BatchDuckSim(None, 8, num_threads=k, backend="c")  # noqa: E731
    make(8).advance(None, 1)  # grow the pool to 7 workers
    small, big, reference = make(2), make(4), make(1)
    for _ in range(20):
        small.advance(None, 1)
        big.advance(None, 1)
        reference.advance(None, 1)
    for batch in (small, big):
        assert np.array_equal(batch.outputs.time, reference.outputs.time)
        assert np.array_equal(batch.outputs.qpos, reference.outputs.qpos)


def test_empty_cache_variable_means_the_default_folder(monkeypatch, tmp_path):
    """DUCK_ENV_CACHE="" is unset, not the current folder (where a build would litter)."""
    monkeypatch.setenv("XDG_CACHE_HOME", str(tmp_path))
    monkeypatch.setenv("DUCK_ENV_CACHE", "")
    assert kernel.cache_dir() == tmp_path / "duck_env"
    monkeypatch.setenv("DUCK_ENV_CACHE", str(tmp_path / "mine"))
    assert kernel.cache_dir() == tmp_path / "mine"


def _cached_kernel(folder):
    return next(p for p in folder.glob("duck_kernel-*") if not p.name.endswith(".sha256"))


def test_a_corrupt_cached_kernel_is_rebuilt(monkeypatch, tmp_path, fresh_library):
    """Cache integrity: a cached library that is not byte for byte what its build wrote
    (garbage, truncated, or without its digest) is rebuilt with a warning, never loaded;
    the rebuilt kernel steps as usual."""
    monkeypatch.setenv("DUCK_ENV_CACHE", str(tmp_path))
    kernel.load_library()
    target = _cached_kernel(tmp_path)
    for damage in ("garbage", "truncated", "no digest"):
        kernel.load_library.cache_clear()
        if damage == "no digest":
            (tmp_path / (target.name + ".sha256")).unlink()
        else:
            data = target.read_bytes()
            scratch = tmp_path / "scratch"
            scratch.write_bytes(b"\x7fELF garbage" * 100 if damage == "garbage"
                                else data[: len(data) // 2])
            os.replace(scratch, target)  # a new file: the loaded one stays mapped intact
        with pytest.warns(UserWarning, match="rebuilding"):
            kernel.load_library()
        assert kernel._intact(target)
    sim = DuckSim(DuckConfig(), backend="c")
    sim.advance(16)
    assert sim.data.time > 0


def test_a_shared_or_foreign_cached_kernel_is_not_loaded(monkeypatch, tmp_path, fresh_library):
    """Cache safety: loading a shared library runs its code, so a kernel in a folder anyone
    may write to (not sticky), or a kernel file others may write, is refused with an
    error that names the fix; ``auto`` then falls back to NumPy with a warning."""
    monkeypatch.setenv("DUCK_ENV_CACHE", str(tmp_path))
    kernel.load_library()
    target = _cached_kernel(tmp_path)
    kernel.load_library.cache_clear()
    tmp_path.chmod(0o777)
    with pytest.raises(kernel.KernelUnavailable, match="writable by everyone"):
        kernel.load_library()
    kernel.load_library.cache_clear()
    with pytest.warns(kernel.KernelFallbackWarning, match="writable by everyone"):
        assert kernel.resolve_backend("auto") == "numpy"
    kernel.load_library.cache_clear()
    tmp_path.chmod(0o700)
    target.chmod(0o777)
    with pytest.raises(kernel.KernelUnavailable, match="writable by others"):
        kernel.load_library()


def test_a_fresh_build_follows_the_trust_rule_of_a_cached_load(monkeypatch, tmp_path,
                                                                fresh_library):
    """Cache safety of a fresh build: with no kernel cached yet, a DUCK_ENV_CACHE folder
    that anyone may write to (not sticky) is refused before anything is compiled into it
    (``auto`` falls back to NumPy with the warning; the folder stays empty); a sticky
    shared folder (like /tmp) is accepted: the kernel is built there, with no leftovers,
    not writable by others, and loaded."""
    shared = tmp_path / "shared"
    shared.mkdir()
    shared.chmod(0o777)
    monkeypatch.setenv("DUCK_ENV_CACHE", str(shared))
    with pytest.raises(kernel.KernelUnavailable, match="writable by everyone"):
        kernel.load_library()
    kernel.load_library.cache_clear()
    with pytest.warns(kernel.KernelFallbackWarning, match="writable by everyone"):
        assert kernel.resolve_backend("auto") == "numpy"
    assert list(shared.iterdir()) == []

    kernel.load_library.cache_clear()
    kernel._warn_fallback.cache_clear()
    shared.chmod(0o1777)
    lib = kernel.load_library()
    built = Path(lib._name)
    assert built.parent == shared and kernel._intact(built)
    assert sorted(shared.iterdir()) == [built, built.with_name(built.name + ".sha256")]
    assert not built.stat().st_mode & 0o022
    assert kernel.resolve_backend("c") == "c"


def test_ctypes_mirrors_match_the_c_structs_field_by_field(monkeypatch):
    """Layout contract: abi.py's ctypes mirrors have the C structs' fields in the same
    order at the same offsets; a mirror with two fields swapped (same size, so a size
    check passes) is refused by name and offset."""
    lib = kernel.load_library()
    abi.check_layout(lib)
    fields = list(abi.KernelTables._fields_)
    i = next(k for k, (name, _) in enumerate(fields) if name == "travel_gain")
    fields[i - 1], fields[i] = fields[i], fields[i - 1]  # two doubles: the size is unchanged
    swapped = type("KernelTables", (ctypes.Structure,), {"_fields_": fields})
    assert ctypes.sizeof(swapped) == ctypes.sizeof(abi.KernelTables)
    monkeypatch.setattr(abi, "KernelTables", swapped)
    with pytest.raises(kernel.KernelUnavailable, match="does not match its C struct"):
        abi.check_layout(lib)


def test_kernel_parameter_columns_match_the_python_channel(monkeypatch):
    """Layout contract of the parameter channel: the kernel's columns are
    duck_env.vehicle.parameters.NAMES in order; a reordered Python list is refused."""
    lib = kernel.load_library()
    abi.check_parameters(lib)
    names = list(parameters.NAMES)
    names[3], names[4] = names[4], names[3]
    monkeypatch.setattr(parameters, "NAMES", tuple(names))
    with pytest.raises(kernel.KernelUnavailable, match="parameter columns"):
        abi.check_parameters(lib)


def _mjcb_time() -> ctypes.c_void_p:
    """MuJoCo's global timer callback pointer, read from the loaded library."""
    library = next(Path(mujoco.__file__).parent.glob("libmujoco.so*"), None)
    if library is None:
        pytest.skip("no libmujoco.so beside the mujoco package (not Linux)")
    return ctypes.c_void_p.in_dll(ctypes.CDLL(str(library)), "mjcb_time")


def test_kernel_pauses_mujoco_timers_while_stepping_and_restores_them():
    """Side-effect contract: MuJoCo's timer callback is switched off only during a kernel
    call (the duck model's MjData.timer durations stay 0; the callback is back after the
    call, so another model's timers still run), and kept on under
    ``duck_keep_mujoco_timers(1)`` (DUCK_ENV_MUJOCO_TIMERS=1); the physics is the same
    either way, bit for bit."""
    lib = kernel.load_library()
    callback = _mjcb_time()
    before = callback.value
    step = int(mujoco.mjtTimer.mjTIMER_STEP)
    observations = []
    try:
        for keep in (0, 1):
            lib.duck_keep_mujoco_timers(keep)
            env = gym.make(ENV_ID, backend="c")
            obs, _ = env.reset(seed=5)
            data = env.unwrapped.data
            data.timer[step].duration = 0.0
            for _ in range(10):
                obs, *_ = env.step(np.array([0.4, -0.7]))
            assert callback.value == before
            assert (data.timer[step].duration > 0.0) == bool(keep)
            observations.append(obs)
    finally:
        lib.duck_keep_mujoco_timers(int(kernel.keep_mujoco_timers()))
    other = mujoco.MjData(env.unwrapped.model)
    mujoco.mj_step(env.unwrapped.model, other)
    assert other.timer[step].duration > 0.0 and before is not None
    assert np.array_equal(observations[0], observations[1])


@pytest.mark.parametrize("copier", ["deepcopy", "pickle"])
def test_records_stay_one_block_through_copies(copier):
    """Records contract: the float64 records are views of one block (what the envs'
    read-outs gather from, at StepOutputs.positions), and a deep copy or a pickled copy
    is again one block of its own holding the same values."""
    import copy
    import pickle

    batch = BatchDuckSim(None, 3, num_threads=1)
    batch.advance(None, 4)
    out = batch.outputs
    floats = [name for name in OUTPUT_FIELDS if getattr(out, name).dtype == np.float64]
    for name in floats:
        assert getattr(out, name).base is out.block, name
        assert np.array_equal(out.block[out.positions(name)], getattr(out, name)), name
    twin = copy.deepcopy(out) if copier == "deepcopy" else pickle.loads(pickle.dumps(out))
    assert not np.shares_memory(twin.block, out.block)
    for name in OUTPUT_FIELDS:
        assert np.array_equal(getattr(twin, name), getattr(out, name)), name
        if name in floats:
            assert getattr(twin, name).base is twin.block, name
    twin.qpos[1, 0] = 123.0  # written through a field, read at its position in the block
    assert twin.block[twin.positions("qpos")[1, 0]] == 123.0 and out.qpos[1, 0] != 123.0
