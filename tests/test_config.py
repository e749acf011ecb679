"""DuckConfig: validation contract and derived physical quantities."""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest

from duck_env import DuckConfig, HullConfig, MechanismConfig, StopConfig


def test_defaults_are_valid_and_physical():
    """Contract: the default config constructs and its derived quantities are the
    geometric formulas (cylinder volume πD²/4·L, plates c·s·t, rods πd²/4·l)."""
    cfg = DuckConfig()
    hull, mech = cfg.hull, cfg.mechanism
    assert cfg.hull.volume == pytest.approx(math.pi * 0.12**2 / 4 * 0.50, rel=1e-12)
    assert cfg.fin_volume == pytest.approx(mech.fin_chord * mech.fin_span * mech.fin_thickness)
    assert cfg.shaft_volume == pytest.approx(
        math.pi * mech.shaft_diameter**2 / 4 * mech.shaft_length
    )
    assert cfg.displaced_volume == pytest.approx(
        hull.volume + 2 * cfg.shaft_volume + 4 * cfg.fin_volume, rel=1e-12
    )
    assert cfg.total_mass == pytest.approx(
        cfg.hull_mass + 2 * mech.shaft_mass + 4 * cfg.fin_mass, rel=1e-12
    )
    assert 0 < cfg.hull_mass < cfg.total_mass
    assert cfg.fin_mode == "passive" and cfg.hull_fixed is False


def test_default_vehicle_is_neutrally_buoyant():
    """Archimedes (the paper's eq. 4): weight = buoyancy, ρ g V_displaced = m_total g."""
    cfg = DuckConfig()
    buoyancy = cfg.rho * cfg.gravity * cfg.displaced_volume
    weight = cfg.total_mass * cfg.gravity
    assert buoyancy == pytest.approx(weight, rel=1e-12)
    sea = DuckConfig(rho=1025.0)
    assert sea.total_mass == pytest.approx(1025.0 * sea.displaced_volume, rel=1e-12)
    assert sea.total_mass > cfg.total_mass  # denser water floats a heavier hull


def test_explicit_hull_mass_is_used():
    """Contract: hull.mass overrides the neutral-buoyancy default."""
    cfg = DuckConfig(hull=HullConfig(mass=3.0))
    assert cfg.hull_mass == 3.0
    assert cfg.total_mass == pytest.approx(3.0 + 2 * 0.022 + 4 * 0.015)


@pytest.mark.parametrize(
    ("changes", "word"),
    [
        ({"rho": -1.0}, "rho"),
        ({"rho": 0.0}, "rho"),
        ({"fin_mass": 0.0}, "fin_mass"),
        ({"timestep": math.nan}, "timestep"),
        ({"timestep": 0.0}, "timestep"),
        ({"gravity": -9.81}, "gravity"),
        ({"fin_mode": "open"}, "fin_mode"),
        ({"hull_fixed": 1}, "hull_fixed"),
        ({"rho": math.inf}, "rho"),
        ({"rho": "1000"}, "rho"),
    ],
)
def test_invalid_top_level_field_raises_naming_it(changes, word):
    """Contract: an invalid value raises ValueError whose message names the field."""
    cfg = DuckConfig()
    with pytest.raises(ValueError, match=word):
        dataclasses.replace(cfg, **changes)


def test_invalid_subconfig_fields_raise_naming_them():
    """Contract: sub-config validation names the offending field (hull length, stops)."""
    cfg = DuckConfig()
    with pytest.raises(ValueError, match="length"):
        dataclasses.replace(cfg.hull, length=-1.0)
    with pytest.raises(ValueError, match="buffer_angle"):
        dataclasses.replace(cfg.stops, buffer_angle=cfg.stops.open_angle)
    with pytest.raises(ValueError, match="buffer_angle"):
        StopConfig(buffer_angle=2.0, open_angle=1.0)
    with pytest.raises(ValueError, match="fin_root"):
        MechanismConfig(fin_root=0.1)  # fin would stick out below the 16 cm shaft
    with pytest.raises(ValueError, match="buoyancy_offset"):
        HullConfig(buoyancy_offset=0.07)  # outside the 12 cm hull


def test_stiff_gear_below_two_timesteps_rejected():
    """Contract: a stop or gear time constant MuJoCo would silently soften (< 2 h) is
    rejected, naming the field."""
    stiff = {"bar_timeconst": 0.02, "buffer_timeconst": 0.02, "gear_timeconst": 0.02,
             "shaft_timeconst": 0.02}
    for name in stiff:
        with pytest.raises(ValueError, match=name):
            DuckConfig(timestep=0.01, stops=StopConfig(**{**stiff, name: 0.015}))
    DuckConfig(timestep=0.01, stops=StopConfig(**stiff))  # exactly 2 h is fine
    DuckConfig(timestep=0.01, stops=StopConfig(**{**stiff, "shaft_timeconst": None}))


def test_impossible_neutral_buoyancy_rejected():
    """Archimedes: neutral buoyancy needs m_fins + m_shafts < ρV; else ValueError."""
    with pytest.raises(ValueError, match="neutral buoyancy"):
        DuckConfig(fin_mass=2.0)


def test_config_is_frozen():
    """Contract: DuckConfig is immutable (frozen dataclass)."""
    cfg = DuckConfig()
    with pytest.raises(dataclasses.FrozenInstanceError):
        cfg.rho = 1025.0  # type: ignore[misc]


@pytest.mark.parametrize("value", ["1000", None, [1000.0], np.float32(-1.0), np.int64(0),
                                   True, float("nan")])
def test_every_kind_of_bad_number_is_rejected(value):
    """Validation holds for any input type, not only Python floats: strings, None, lists,
    booleans and out-of-range NumPy scalars raise a ValueError naming the field."""
    with pytest.raises(ValueError, match="rho"):
        DuckConfig(rho=value)
    with pytest.raises(ValueError, match="mechanism.torque_limit"):
        MechanismConfig(torque_limit=value)


def test_numpy_scalars_are_stored_as_floats():
    """A valid NumPy scalar is checked like a float and stored as one (so configs compare,
    hash and serialize the same whatever type built them)."""
    cfg = DuckConfig(rho=np.float32(1025.0), gravity=np.int64(10))
    assert type(cfg.rho) is float and cfg.rho == 1025.0 and type(cfg.gravity) is float
    assert DuckConfig(rho=np.float64(1025.0)) == DuckConfig(rho=1025.0)


def test_config_from_a_nested_dict():
    """A YAML-shaped dict (an rl-zoo hyperparameter file's env_kwargs) builds the same
    DuckConfig as the dataclasses, in the envs too; unknown fields are named."""
    import gymnasium as gym

    values = {"rho": 1025.0, "mechanism": {"torque_limit": 2.0}, "stops": {"open_angle": 1.5}}
    expected = DuckConfig(rho=1025.0, mechanism=MechanismConfig(torque_limit=2.0),
                          stops=StopConfig(open_angle=1.5))
    assert DuckConfig.from_dict(values) == expected
    assert gym.make("duck_env/DuckSwim-v1", config=values).unwrapped.config == expected
    with pytest.raises(ValueError, match="unknown MechanismConfig fields: \\['torq'\\]"):
        DuckConfig.from_dict({"mechanism": {"torq": 1.0}})
