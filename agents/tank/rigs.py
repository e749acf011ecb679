"""Rigs of the virtual tank: the env's own force code, on a plate held or pushed in water.

Each rig builds a DuckSwim-v1 vehicle (:class:`~duck_env.DuckConfig`, changed only where the
rig says), sets its state, advances it by one physics substep through the backend's
stepper (the compiled kernel or the NumPy reference, :mod:`duck_env.physics.kernel`) and
reads what that substep did: the water wrench records of the fin bodies, or the
acceleration the water's added mass allowed. Nothing here computes a water force: the
force law is the one :func:`duck_env.physics.hydro.hydrodynamic_loads` and
``duck_kernel.c`` apply in the env.

* :func:`steady_fin`: the hull clamped (the bollard rig), one fin held open and a steady
  uniform current (the parameter channel's ``current``) meeting it at α. The fin's
  records of that substep, drag (Morison drag, circulation and its quarter-chord couple)
  plus the velocity-product added-mass wrench (the Munk couple, which the plate law takes
  out), give C_N, C_T and the centre of pressure.
* :func:`plate_added_mass`: a towing carriage. The hull slides on a rail (a slide joint
  added to the clamped hull), the shafts and fin hinges are held rigid (a 10⁶ kg·m²
  armature: a sting, with no soft constraint to give), a known force pushes the carriage
  from rest, and the carriage's acceleration gives the rig's inertia. Its difference from
  the same rig with the fins' added-mass coefficient switched off is the fins' added mass,
  for a plate translating normal to itself.
* :func:`fin_pair_strokes`: the vehicle's own fin pairs on the paper's drive, the hull
  held (a bollard), recorded at every substep: thrust, impulse and work per stroke, and
  when the pairs open and fold.
* :func:`oscillating_plate`: the carriage driven back and forth, x = X(1 − cos ωt), with
  the fin pairs locked open (one plate 2c × s each, normal to the rail) at a
  Keulegan–Carpenter number KC = 2πX/a (a the plate's short side): the pairs' water force
  at every substep (the ``fin_force`` record: drag and added-mass reaction) and the
  Morison coefficients a least-squares fit of a cycle finds in it.
* :func:`impulsive_start`: the same carriage brought from rest to a steady speed over a
  fraction of a plate width, and its force history.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass, replace

import mujoco
import numpy as np

from duck_env import DuckConfig, DuckSim
from duck_env.simulation.batch import BatchDuckSim
from duck_env.vehicle.parameters import CURRENT

WATER_KINEMATIC_VISCOSITY = 1.0e-6  # m²/s: fresh water at 20 °C (ITTC: 1.0034e-6)
STREAM_SPEED = 0.5  # m/s: a fin's speed on the paper's drive (ω·r ≈ 3-7 rad/s × 0.1 m)
CARRIAGE_FORCE = 10.0  # N on the carriage; the response from rest is linear in it
HOLD_ARMATURE = 1.0e6  # kg·m² on each held hinge: the sting (no soft constraint to leak)
STACKED_BUFFER = 1e-6  # rad: the buffer of the stacked-pair rig, the fins flat on each other
OFF = 1e-9  # an added-mass coefficient that switches the fins' added mass off (must be > 0)
ARRANGEMENTS = ("single", "stacked", "open")
LEADING_EDGES = ("hinge", "free")


def env_fin(base: DuckConfig | None = None) -> tuple[float, float]:
    """(chord, span) (m) of one fin of ``base`` (default: DuckSwim-v1's 4 × 10 cm)."""
    mech = (base or DuckConfig()).mechanism
    return mech.fin_chord, mech.fin_span


def env_aspect_ratio(arrangement: str, base: DuckConfig | None = None) -> float:
    """The plate aspect ratio (long side over short, ≥ 1) of ``base``'s fins as
    ``arrangement``: one fin or the folded (stacked) pair, c × s; the open pair, 2c × s."""
    chord, span = env_fin(base)
    width = 2.0 * chord if arrangement == "open" else chord
    return max(width, span) / min(width, span)


def plate_geometry(aspect_ratio: float | None, arrangement: str = "single",
                   base: DuckConfig | None = None) -> tuple[float, float]:
    """Fin (chord, span) (m) that makes a plate of ``aspect_ratio`` (b/a ≥ 1, the span the
    long side) as ``arrangement``, with the env fin's area c·s kept (so a plate of the
    env's aspect ratio is the env's fin); ``None``: the env's fin itself."""
    if arrangement not in ARRANGEMENTS:
        raise ValueError(f"arrangement must be one of {ARRANGEMENTS}, got {arrangement!r}")
    chord, span = env_fin(base)
    if aspect_ratio is None:
        return chord, span
    if not (math.isfinite(aspect_ratio) and aspect_ratio >= 1.0):
        raise ValueError(f"aspect_ratio={aspect_ratio!r} must be finite and >= 1")
    area = chord * span
    if arrangement == "open":  # the pair's plate 2c × s: s/(2c) = AR, c·s = area
        chord = math.sqrt(area / (2.0 * aspect_ratio))
        return chord, 2.0 * aspect_ratio * chord
    chord = math.sqrt(area / aspect_ratio)
    return chord, aspect_ratio * chord


def rig_config(chord: float, span: float, base: DuckConfig | None = None,
               **changes) -> DuckConfig:
    """``base`` (default ``DuckConfig()``) on the clamped-hull rig, in zero gravity (the
    rigs read water wrenches, not weight), with fins of ``chord`` × ``span`` (m) (the
    shaft lengthened if the fin needs it) and any other top-level ``changes``. The
    coefficients stay the base's: C_D, C_A and the pair factors are constants of the
    config, the lift slope its finite-span law of the fin's own aspect ratio."""
    base = base or DuckConfig()
    mech = base.mechanism
    # (1 cm of rod below a lengthened fin: the check fin_root + span ≤ length is exact)
    mech = replace(mech, fin_chord=chord, fin_span=span,
                   shaft_length=max(mech.shaft_length, mech.fin_root + span + 0.01))
    fields = {"hull_fixed": True, "gravity": 0.0, "mechanism": mech, **changes}
    return replace(base, **fields)


def _fin_row(tables, body: int) -> int:
    return int(np.searchsorted(tables.body_ids, body))


@dataclass(frozen=True)
class SteadyFinSweep:
    """One fin held in a steady stream at angles of attack ``alpha``: coefficients on the
    fin's own area c·s and the stream's dynamic pressure ½ρU².

    ``normal``: C_N (along the plate normal, positive downstream); ``chordwise``: C_T
    (along the chord, positive downstream); ``centre_of_pressure``: x_cp/c from the
    leading edge (NaN where C_N = 0); ``munk_residual``: the velocity-product added-mass
    moment about the span axis over ½ρU²·c²·s (the Munk couple left after the plate law
    removes it).
    """

    aspect_ratio: float  # span / chord of the fin
    chord: float  # m
    span: float  # m
    speed: float  # stream speed U (m/s)
    leading_edge: str  # "hinge" or "free": the edge the stream meets first
    backend: str
    lift_slope: float  # the config's circulatory lift slope (1/rad)
    drag_coefficient: float  # the config's broadside C_D
    alpha: np.ndarray  # rad
    normal: np.ndarray
    chordwise: np.ndarray
    centre_of_pressure: np.ndarray
    munk_residual: np.ndarray

    @property
    def reynolds(self) -> float:
        """U·c/ν of the rig, fresh water at 20 °C."""
        return self.speed * self.chord / WATER_KINEMATIC_VISCOSITY

    @property
    def lift(self) -> np.ndarray:
        """C_L, normal to the stream: C_N cos α − C_T sin α."""
        return self.normal * np.cos(self.alpha) - self.chordwise * np.sin(self.alpha)

    @property
    def drag(self) -> np.ndarray:
        """C_D, along the stream: C_N sin α + C_T cos α."""
        return self.normal * np.sin(self.alpha) + self.chordwise * np.cos(self.alpha)

    def at(self, alpha_deg: float) -> int:
        """Index of the swept angle ``alpha_deg`` (degrees); ``KeyError`` if not swept."""
        hits = np.flatnonzero(np.isclose(np.degrees(self.alpha), alpha_deg, atol=1e-9))
        if not len(hits):
            raise KeyError(f"α = {alpha_deg}° was not swept")
        return int(hits[0])

    def stall_angle(self) -> float:
        """The first swept α (degrees) from which C_N has reached its broadside value
        C_N(90°) (the plate law's cap), or NaN if no swept angle reaches it; needs 90° in
        the sweep."""
        cap = self.normal[self.at(90.0)]
        reached = np.flatnonzero(self.normal >= cap * (1.0 - 1e-9))
        return float(np.degrees(self.alpha[reached[0]])) if len(reached) else math.nan


def steady_fin(alphas_deg: Sequence[float], aspect_ratio: float | None = None, *,
               speed: float = STREAM_SPEED, leading_edge: str = "hinge",
               backend: str | None = None, base: DuckConfig | None = None) -> SteadyFinSweep:
    """Hold one open fin (the left pair's fin A, its pair at the limit bar) of aspect ratio
    ``aspect_ratio`` (span/chord; ``None``: the env's fin) in a steady stream of ``speed``
    (m/s) at each angle of attack of ``alphas_deg`` (degrees, between the stream and the
    chord, in the chord-normal plane), meeting its ``leading_edge`` first.

    One vehicle per angle, in one batch: the current is set so the water meets the fin at
    α, the batch advances one substep on ``backend`` and the fin's records of that substep
    give the coefficients. The open pair's normal-force factor is 1, so the fin feels an
    isolated plate's force. (One substep from a fresh wake: with
    ``mechanism.fin_wagner_lag`` on, the circulation read here is Φ(0), half the steady
    one; :func:`step_response` follows it in time.)
    """
    if leading_edge not in LEADING_EDGES:
        raise ValueError(f"leading_edge must be one of {LEADING_EDGES}, got {leading_edge!r}")
    if not (math.isfinite(speed) and speed > 0.0):
        raise ValueError(f"speed={speed!r} must be finite and > 0 m/s")
    alpha = np.radians(np.asarray(alphas_deg, dtype=float).reshape(-1))
    chord, span = plate_geometry(aspect_ratio, "single", base)
    config = rig_config(chord, span, base, fin_mode="locked_open")
    batch = BatchDuckSim(config, len(alpha), backend=backend)
    body = int(batch.index.fin_a_bodies[0])
    row = _fin_row(batch.tables, body)
    # the fin's axes at the rest pose (x chord from the hinge, y normal, z span), all alike
    rotation = batch.datas[0].xmat[body].reshape(3, 3).copy()
    sign = 1.0 if leading_edge == "hinge" else -1.0  # the water flows hinge -> free edge
    water = speed * np.stack([sign * np.cos(alpha), np.sin(alpha), np.zeros_like(alpha)], 1)
    batch.stepper.parameters[:, CURRENT] = water @ rotation.T  # body -> world axes
    batch.advance(None, 1)
    if not batch.hydro_fresh.all():
        raise RuntimeError("a steady-fin rig simulation did not complete its substep")
    out = batch.outputs
    wrench = out.drag[:, row] + out.added_mass_bias[:, row]  # [torque, force], body axes
    mech = config.mechanism
    pressure_area = 0.5 * config.rho * speed**2 * chord * span
    normal = wrench[:, 4] / pressure_area
    with np.errstate(invalid="ignore", divide="ignore"):
        from_hinge = np.where(wrench[:, 4] != 0.0, wrench[:, 2] / wrench[:, 4], np.nan)
    centre = from_hinge if leading_edge == "hinge" else chord - from_hinge
    return SteadyFinSweep(
        aspect_ratio=span / chord, chord=chord, span=span, speed=speed,
        leading_edge=leading_edge, backend=batch.backend, lift_slope=mech.lift_slope,
        drag_coefficient=mech.fin_drag_coefficient, alpha=alpha, normal=normal,
        chordwise=sign * wrench[:, 3] / pressure_area, centre_of_pressure=centre / chord,
        munk_residual=out.added_mass_bias[:, row, 2] / (pressure_area * chord),
    )


@dataclass(frozen=True)
class AddedMassPoint:
    """The added mass of a plate (one fin pair) pushed from rest normal to itself.

    ``coefficient`` is DNV's C_A = m_a / (ρ·(π/4)·a²·b), a the short side, b the long.
    ``sting_leak``: the largest acceleration of a held hinge point (the hinge's angular
    acceleration times the fin's reach below the shaft hinge) over the carriage's (0 for a
    rigid sting).
    """

    arrangement: str  # "stacked" (the folded pair, c × s) or "open" (2c × s)
    aspect_ratio: float  # b/a
    short_side: float  # a (m)
    long_side: float  # b (m)
    added_mass: float  # kg, the whole pair
    coefficient: float
    sting_leak: float
    backend: str


def _sting(spec: mujoco.MjSpec) -> None:
    """Hold every shaft and fin hinge by :data:`HOLD_ARMATURE` (a rigid sting)."""
    for side in ("left", "right"):
        for part in ("shaft", "fin_a", "fin_b"):
            spec.joint(f"{part}_{side}").armature = HOLD_ARMATURE


def _carriage_sim(config: DuckConfig, axis: np.ndarray,
                  backend: str | None) -> tuple[DuckSim, int, int]:
    """The carriage rig of ``config``: the hull on a rail (a slide joint) along world
    ``axis``, held by the sting; (sim, the rail's DoF, its qpos address)."""

    def carriage(spec: mujoco.MjSpec) -> None:
        spec.body("hull").add_joint(name="tank_carriage", type=mujoco.mjtJoint.mjJNT_SLIDE,
                                    axis=axis.tolist())
        _sting(spec)

    sim = DuckSim(config, spec_hook=carriage, backend=backend)
    joint = mujoco.mj_name2id(sim.model, mujoco.mjtObj.mjOBJ_JOINT, "tank_carriage")
    return sim, int(sim.model.jnt_dofadr[joint]), int(sim.model.jnt_qposadr[joint])


def _carriage(config: DuckConfig, axis: np.ndarray, force: float,
              backend: str | None) -> tuple[float, float, DuckSim]:
    """(inertia F/a (kg), sting leak, sim) of the carriage rig of ``config`` on a rail
    along world ``axis``, pushed by ``force`` (N) from rest for one substep."""
    sim, dof, _ = _carriage_sim(config, axis, backend)
    sim.data.xfrc_applied[sim.index.hull_body, :3] = force * axis  # at the hull's centre
    sim.step()
    qacc = sim.stepper.outputs.qacc[0]
    accel = float(qacc[dof])
    ix = sim.index
    held = np.concatenate([ix.shaft_dof, ix.fin_a_dof, ix.fin_b_dof])
    mech = config.mechanism
    reach = mech.fin_root + mech.fin_span + 2.0 * mech.fin_chord  # farthest fin point
    return force / accel, float(np.abs(qacc[held]).max() * reach / abs(accel)), sim


def plate_added_mass(arrangement: str, aspect_ratio: float | None = None, *,
                     force: float = CARRIAGE_FORCE, backend: str | None = None,
                     base: DuckConfig | None = None) -> AddedMassPoint:
    """The added mass of one fin pair, as a plate of ``aspect_ratio`` (b/a; ``None``: the
    env's fins) pushed normal to itself from rest on the carriage rig by ``force`` (N).

    ``arrangement``: ``"open"``, the pair at its limit bar, coplanar, one plate 2c × s
    normal to the hull axis (the rail along it); ``"stacked"``, the pair folded flat on
    each other (the buffer at :data:`STACKED_BUFFER`), one plate c × s, the rail across
    the hull. The fins' added mass is the carriage's inertia less that of the same rig
    with the fins' added-mass coefficient off, shared by the two pairs.
    """
    if arrangement not in ("open", "stacked"):
        raise ValueError(f"arrangement must be 'open' or 'stacked', got {arrangement!r}")
    base = base or DuckConfig()
    chord, span = plate_geometry(aspect_ratio, arrangement, base)
    if arrangement == "open":
        changes = {"fin_mode": "locked_open"}
        axis = np.array([1.0, 0.0, 0.0])  # the open pair's normal is the stroke direction
        width = 2.0 * chord
    else:
        changes = {"fin_mode": "locked_closed", "stops": replace(base.stops,
                                                               buffer_angle=STACKED_BUFFER)}
        axis = np.array([0.0, 1.0, 0.0])  # folded, the fins point aft: normals across
        width = chord
    config = rig_config(chord, span, base, **changes)
    with_water, leak, sim = _carriage(config, axis, force, backend)
    for fin in (*sim.index.fin_a_bodies, *sim.index.fin_b_bodies):  # the rail is normal
        normal = sim.data.xmat[fin].reshape(3, 3)[:, 1]
        if abs(abs(normal @ axis) - 1.0) > 1e-6:
            raise RuntimeError(f"the {arrangement} fins are not normal to the carriage rail")
    off = replace(config, mechanism=replace(config.mechanism, fin_added_mass_coefficient=OFF))
    without, leak_off, _ = _carriage(off, axis, force, backend)
    added = 0.5 * (with_water - without)  # two pairs on the carriage
    short, long_ = min(width, span), max(width, span)
    coefficient = added / (config.rho * math.pi / 4.0 * short**2 * long_)
    return AddedMassPoint(arrangement=arrangement, aspect_ratio=long_ / short,
                          short_side=short, long_side=long_, added_mass=added,
                          coefficient=coefficient, sting_leak=max(leak, leak_off),
                          backend=sim.backend)


FIN_PAIR_OPEN_MARGIN = math.radians(10.0)  # a pair is "open" within this of its bar
FIN_PAIR_FOLD_MARGIN = math.radians(5.0)  # ... "folded" within this of its buffer


@dataclass(frozen=True)
class FinPairStrokes:
    """The vehicle's own fin pairs on the paper's drive φ = A sin(2πt/t0), hull held in
    still water (a bollard): per-stroke figures over the steady cycles (the first cycle,
    from rest, left out), both feet. Power stroke: the shaft swinging aft (φ̇ > 0)."""

    period: float  # s, t0
    cycles: int  # steady cycles averaged
    mean_thrust: float  # N, time mean of both pairs' hydrodynamic force along hull x
    impulse_per_stroke: float  # N·s, one foot's force along hull x over a power stroke
    work_per_cycle: float  # J, both shafts' positive mechanical work per cycle
    mean_power: float  # W, both shafts' mean mechanical power
    open_share: float  # share of power-stroke time a pair is open (within 10° of its bar)
    folded_share: float  # share of recovery time a pair is folded (within 5° of its buffer)
    open_delay: float  # s, median time from a power stroke's start to its pair opening
    fold_delay: float  # s, median time from a recovery's start to its pair folding

    def numbers(self) -> np.ndarray:
        return np.array([self.mean_thrust, self.impulse_per_stroke,
                         self.work_per_cycle, self.mean_power, self.open_share,
                         self.folded_share, self.open_delay, self.fold_delay])


def _first_true_delays(mask: np.ndarray, starts: np.ndarray, ends: np.ndarray,
                       time: np.ndarray) -> list[float]:
    """Per stroke [start, end): the time from its start to the first substep where
    ``mask`` holds (strokes where it never does are left out)."""
    delays = []
    for start, end in zip(starts, ends, strict=True):
        hits = np.flatnonzero(mask[start:end])
        if hits.size:
            delays.append(float(time[start + hits[0]] - time[start]))
    return delays


def fin_pair_strokes(period: float, *, cycles: int = 6, amplitude_deg: float = 60.0,
                     backend: str | None = None) -> FinPairStrokes:
    """Run the paper's drive at ``period`` (s) through the servo on the held hull for
    ``cycles + 1`` cycles (``backend``: ``"c"``, ``"numpy"``, or the default) and reduce
    every 1.25-ms substep of the steady cycles to :class:`FinPairStrokes`. (No peak force:
    the fins' added-mass reaction spikes for a substep where a fin meets its stop, the
    impact spikes of docs/paper.md.)"""
    import duck_env
    from agents.policies.sinusoidal import SinusoidalPolicy
    from duck_env.simulation.recording import SubstepRecorder

    if not (math.isfinite(period) and period > 0):
        raise ValueError(f"period must be > 0 s, got {period!r}")
    if cycles < 1:
        raise ValueError(f"cycles must be >= 1, got {cycles}")
    config = replace(DuckConfig(), hull_fixed=True)
    env = duck_env.make(duck_env.ENV_ID_V1, config=config, episode_seconds=(cycles + 1) * period,
                        reset_noise_scale=0.0, backend=backend)
    policy = SinusoidalPolicy(env.unwrapped, amplitude_deg=amplitude_deg, period_s=period)
    recorder = SubstepRecorder()
    env.unwrapped.substep_callbacks.append(recorder)
    obs, _ = env.reset(seed=0)
    state, done = None, False
    while not done:
        action, state = policy.predict(obs, state)
        obs, _, terminated, truncated, info = env.step(action)
        done = terminated or truncated
    env.close()
    if info["diverged"]:
        raise RuntimeError(f"the fin-pair rig at t0 = {period} s diverged")
    trace = recorder.trace()
    h, time = trace.timestep, trace.time
    steady = time > period + 1e-9
    force = trace.fin_force[steady]
    fins, speed, t = trace.fin_angle[steady], trace.shaft_velocity[steady], time[steady]
    stops = config.stops
    opened = fins >= stops.open_angle - FIN_PAIR_OPEN_MARGIN
    folded = fins <= stops.buffer_angle + FIN_PAIR_FOLD_MARGIN
    power_stroke = speed > 0.0
    impulses, open_delays, fold_delays = [], [], []
    for foot in range(2):
        aft = power_stroke[:, foot].astype(int)
        edges = np.flatnonzero(np.diff(aft)) + 1  # where the stroke direction changes
        bounds = np.concatenate([[0], edges, [len(aft)]])
        starts, ends = bounds[:-1], bounds[1:]
        whole = (starts > 0) & (ends < len(aft))  # strokes cut by the window are dropped
        power = whole & (aft[starts] == 1)
        recovery = whole & (aft[starts] == 0)
        impulses += [float(force[s:e, foot].sum() * h)
                     for s, e in zip(starts[power], ends[power], strict=True)]
        open_delays += _first_true_delays(opened[:, foot], starts[power], ends[power], t)
        fold_delays += _first_true_delays(folded[:, foot], starts[recovery], ends[recovery], t)
    total = force.sum(axis=1)
    positive = np.maximum(trace.power[steady], 0.0).sum()
    return FinPairStrokes(
        period=float(period), cycles=int(cycles),
        mean_thrust=float(total.mean()),
        impulse_per_stroke=float(np.mean(impulses)),
        work_per_cycle=float(positive * h / cycles),
        mean_power=float(trace.power[steady].sum(axis=1).mean()),
        open_share=float(opened[power_stroke].mean()),
        folded_share=float(folded[~power_stroke].mean()),
        open_delay=float(np.median(open_delays)) if open_delays else math.nan,
        fold_delay=float(np.median(fold_delays)) if fold_delays else math.nan)


@dataclass(frozen=True)
class StepResponse:
    """One fin held open in a stream whose direction steps at t = 0 from along the chord
    (α = 0) to each of ``alpha``: C_N at every substep after the step, against the
    reduced time s = 2Ut/c (semichords travelled), over its value at the end."""

    alpha: np.ndarray  # rad, the angles stepped to
    reduced_time: np.ndarray  # (n,) s = 2Ut/c at the end of each substep after the step
    normal: np.ndarray  # (len(alpha), n) C_N after the step
    before: np.ndarray  # (len(alpha),) C_N in the substep before the step (α = 0)
    speed: float  # m/s
    chord: float  # m
    backend: str

    @property
    def growth(self) -> np.ndarray:
        """C_N(s) / C_N at the last substep: 1 from the first substep for a force law
        with no memory; Wagner's Φ(s) for attached-flow circulation."""
        return self.normal / self.normal[:, -1:]


def step_response(alphas_deg: Sequence[float], *, semichords: float = 20.0,
                  speed: float = STREAM_SPEED, backend: str | None = None,
                  base: DuckConfig | None = None) -> StepResponse:
    """The env fin (left pair's fin A, locked open, hull clamped, shafts and hinges held
    by the sting's armature so the fin cannot give way) in a stream of ``speed`` (m/s) along its
    chord for one substep, then turned to each α of ``alphas_deg`` (degrees) and held
    there for ``semichords`` of reduced time s = 2Ut/c; the fin's water wrench read at
    every substep."""
    if not (math.isfinite(semichords) and semichords > 0):
        raise ValueError(f"semichords must be > 0, got {semichords!r}")
    alpha = np.radians(np.asarray(alphas_deg, dtype=float).reshape(-1))
    chord, span = plate_geometry(None, "single", base)
    config = rig_config(chord, span, base, fin_mode="locked_open")
    pressure_area = 0.5 * config.rho * speed**2 * chord * span
    steps = max(1, math.ceil(semichords * chord / (2.0 * speed * config.timestep)))

    before, history, used = [], [], None
    for angle in alpha:
        sim = DuckSim(config, spec_hook=_sting, backend=backend)
        used = sim.backend
        body = int(sim.index.fin_a_bodies[0])
        row = _fin_row(sim.tables, body)
        rotation = sim.data.xmat[body].reshape(3, 3).copy()

        def turn(a: float, sim=sim, rotation=rotation) -> None:
            water = speed * np.array([math.cos(a), math.sin(a), 0.0])
            sim.stepper.parameters[:, CURRENT] = water @ rotation.T

        def normal_now(sim=sim, row=row) -> float:
            out = sim.stepper.outputs
            return float(out.drag[0, row, 4] + out.added_mass_bias[0, row, 4]) / pressure_area

        turn(0.0)
        sim.step()
        before.append(normal_now())
        turn(float(angle))
        series = []
        for _ in range(steps):
            sim.step()
            series.append(normal_now())
        history.append(series)
    reduced = 2.0 * speed * config.timestep * np.arange(1, steps + 1) / chord
    return StepResponse(alpha=alpha, reduced_time=reduced, normal=np.array(history),
                        before=np.array(before), speed=speed, chord=chord, backend=used)


OSCILLATION_SPEED = STREAM_SPEED  # m/s, the carriage's peak speed Xω
TRACKING_HZ = 10.0  # the carriage's position loop (critically damped), over the stroke's rate


@dataclass(frozen=True)
class OscillatingPlate:
    """The open fin pair (a plate a × b, normal to the rail) moved back and forth at
    Keulegan–Carpenter number ``kc`` = 2πX/a: per substep of the steady cycles its
    velocity u (m/s), acceleration u̇ (m/s²) and the pair's water force F (N, along the
    rail), and the Morison coefficients of the least-squares fit
    F = −½ρ C_D (a·b) |u|u − ρ C_A (π/4) a² b u̇ (C_A on DNV's reference, as
    :class:`AddedMassPoint`)."""

    kc: float
    amplitude: float  # X (m)
    period: float  # s
    short_side: float  # a (m)
    long_side: float  # b (m)
    rho: float  # kg/m³
    velocity: np.ndarray
    acceleration: np.ndarray
    force: np.ndarray
    drag_coefficient: float  # fitted C_D
    added_mass_coefficient: float  # fitted C_A
    fit_residual: float  # rms of F less the fit, over the rms of F
    backend: str

    def morison_force(self, drag: float, inertia: float) -> np.ndarray:
        """The force (N) at every recorded substep of a Morison law of coefficients
        ``drag`` (on a·b) and ``inertia`` (on ρ(π/4)a²b), opposing the motion."""
        a, b, u = self.short_side, self.long_side, self.velocity
        return -(0.5 * self.rho * drag * a * b * np.abs(u) * u
                 + self.rho * inertia * math.pi / 4.0 * a * a * b * self.acceleration)

    @property
    def mean_force(self) -> float:
        """The cycle mean of |F| (N)."""
        return float(np.abs(self.force).mean())


def _carriage_rig(config: DuckConfig, axis: np.ndarray, backend: str | None) -> tuple:
    """The carriage rig of ``config`` on a rail along world ``axis``: (sim, the rail's DoF,
    its qpos address, the rig's inertia F/a from rest (kg))."""
    inertia, _, _ = _carriage(config, axis, CARRIAGE_FORCE, backend)
    return (*_carriage_sim(config, axis, backend), inertia)


def _drive_carriage(config: DuckConfig, axis: np.ndarray, motion, steps: int, first: int,
                    backend: str | None) -> tuple[np.ndarray, np.ndarray, np.ndarray, str]:
    """Push the carriage rig along the prescribed ``motion(t)`` → (x, u, u̇) (m, m/s, m/s²)
    for ``steps`` substeps with a critically damped position loop of :data:`TRACKING_HZ`,
    fed forward with the rig's inertia; from substep ``first`` on, the carriage's velocity
    (the one the substep started from), its acceleration and the left fin pair's water
    force along the rail (``fin_force``: drag and added-mass reaction). Returns those and
    the backend."""
    sim, dof, adr, inertia = _carriage_rig(config, axis, backend)
    h, natural = config.timestep, 2.0 * math.pi * TRACKING_HZ
    start = float(sim.data.qpos[adr])
    velocity, acceleration, force = (np.zeros(steps - first) for _ in range(3))
    for k in range(steps):
        target, target_speed, target_accel = motion(k * h)
        x, u = float(sim.data.qpos[adr]) - start, float(sim.data.qvel[dof])
        push = inertia * (target_accel + natural**2 * (target - x)
                          + 2.0 * natural * (target_speed - u))
        sim.data.xfrc_applied[sim.index.hull_body, :3] = push * axis
        sim.step()
        if k >= first:
            out = sim.stepper.outputs
            velocity[k - first] = u
            acceleration[k - first] = float(out.qacc[0, dof])
            force[k - first] = float(out.fin_force[0, 0])
    return velocity, acceleration, force, sim.backend


def _open_pair_rig(base: DuckConfig | None) -> tuple[DuckConfig, np.ndarray, float, float]:
    """The rig config with the fin pairs locked open, the rail along the pairs' normal
    (the hull axis), and the plate's short and long sides (m)."""
    base = base or DuckConfig()
    chord, span = plate_geometry(None, "open", base)
    config = rig_config(chord, span, base, fin_mode="locked_open")
    short, long_ = sorted((2.0 * chord, span))
    return config, np.array([1.0, 0.0, 0.0]), short, long_


def oscillating_plate(kc: float = 10.0, *, cycles: int = 3, speed: float = OSCILLATION_SPEED,
                      backend: str | None = None,
                      base: DuckConfig | None = None) -> OscillatingPlate:
    """Drive the carriage rig (hull on a rail along its axis, the sting holding shafts and
    hinges, the fin pairs locked open: the env's open pair, 2c × s) through
    x = X(1 − cos ωt) at Keulegan–Carpenter number ``kc`` = 2πX/a and peak speed ``speed``
    = Xω (m/s), for ``cycles`` cycles after a first one left out (the start from rest).

    A critically damped position loop of :data:`TRACKING_HZ` on the carriage, fed forward
    with the rig's inertia (:func:`plate_added_mass`'s carriage), pushes the hull; the fit
    uses the carriage's own velocity and acceleration, so a tracking error moves KC a
    little, not the coefficients.
    """
    if not (math.isfinite(kc) and kc > 0):
        raise ValueError(f"kc={kc!r} must be finite and > 0")
    if not (math.isfinite(speed) and speed > 0):
        raise ValueError(f"speed={speed!r} must be finite and > 0 m/s")
    if cycles < 1:
        raise ValueError(f"cycles must be >= 1, got {cycles}")
    config, axis, short, long_ = _open_pair_rig(base)
    amplitude = kc * short / (2.0 * math.pi)
    omega = speed / amplitude
    period = 2.0 * math.pi / omega
    h = config.timestep

    def motion(t: float) -> tuple[float, float, float]:
        return (amplitude * (1.0 - math.cos(omega * t)), amplitude * omega * math.sin(omega * t),
                amplitude * omega**2 * math.cos(omega * t))

    velocity, acceleration, force, used = _drive_carriage(
        config, axis, motion, int(round((cycles + 1) * period / h)), int(round(period / h)),
        backend)
    a, b = short, long_
    regressors = np.stack([-0.5 * config.rho * a * b * np.abs(velocity) * velocity,
                           -config.rho * math.pi / 4.0 * a * a * b * acceleration], axis=1)
    (drag, added), *_ = np.linalg.lstsq(regressors, force, rcond=None)
    residual = force - regressors @ np.array([drag, added])
    return OscillatingPlate(
        kc=2.0 * math.pi * (velocity.max() - velocity.min()) / 2.0 / omega / short,
        amplitude=amplitude, period=period, short_side=short, long_side=long_,
        rho=config.rho, velocity=velocity, acceleration=acceleration, force=force,
        drag_coefficient=float(drag), added_mass_coefficient=float(added),
        fit_residual=float(np.sqrt(np.mean(residual**2) / np.mean(force**2))),
        backend=used)


START_RAMP_CHORDS = 0.25  # chords the plate travels while it is brought up to speed
START_CHORDS = 10.0  # chords recorded from the start


@dataclass(frozen=True)
class ImpulsiveStart:
    """The open fin pair (a plate a × b, normal to the rail) started from rest to
    ``speed`` over ``ramp_chords`` of travel and held there: at every substep its
    travel in chords of a, its velocity, acceleration and water force, and C_D(t) on the
    plate's area a·b and the final speed's dynamic pressure."""

    speed: float  # m/s
    ramp_chords: float
    short_side: float  # a (m)
    long_side: float  # b (m)
    rho: float  # kg/m³
    chords: np.ndarray  # x/a at each substep
    velocity: np.ndarray
    acceleration: np.ndarray
    force: np.ndarray
    backend: str

    @property
    def drag_coefficient(self) -> np.ndarray:
        """−F / (½ρU²·ab) at every substep."""
        return -self.force / (0.5 * self.rho * self.speed**2 * self.short_side
                              * self.long_side)


def impulsive_start(*, speed: float = STREAM_SPEED, ramp_chords: float = START_RAMP_CHORDS,
                    chords: float = START_CHORDS, backend: str | None = None,
                    base: DuckConfig | None = None) -> ImpulsiveStart:
    """Start the carriage rig's open fin pair from rest: the speed rises as
    U·sin²(πt/2T) over the ramp's ``ramp_chords`` of travel (T = 2·ramp_chords·a/U), then
    stays U (m/s) until the plate has travelled ``chords`` plate widths a."""
    if not (math.isfinite(speed) and speed > 0):
        raise ValueError(f"speed={speed!r} must be finite and > 0 m/s")
    if not (0 < ramp_chords < chords):
        raise ValueError(f"need 0 < ramp_chords < chords, got {ramp_chords!r}, {chords!r}")
    config, axis, short, long_ = _open_pair_rig(base)
    ramp = 2.0 * ramp_chords * short / speed  # s: a sin² ramp covers U·T/2
    rate = math.pi / (2.0 * ramp)

    def motion(t: float) -> tuple[float, float, float]:
        if t >= ramp:
            return speed * (t - ramp / 2.0), speed, 0.0
        return (speed * (t / 2.0 - math.sin(2.0 * rate * t) / (4.0 * rate)),
                speed * math.sin(rate * t) ** 2, speed * rate * math.sin(2.0 * rate * t))

    end = ramp + (chords - ramp_chords) * short / speed
    steps = int(round(end / config.timestep))
    velocity, acceleration, force, used = _drive_carriage(config, axis, motion, steps, 0,
                                                          backend)
    travel = np.cumsum(velocity) * config.timestep / short
    return ImpulsiveStart(speed=speed, ramp_chords=ramp_chords, short_side=short,
                          long_side=long_, rho=config.rho, chords=travel, velocity=velocity,
                          acceleration=acceleration, force=force, backend=used)
