"""scripts/export_mjcf.py: the vehicle as MJCF for other tools, saying what it lacks."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import mujoco
import numpy as np

from duck_env import DuckConfig
from duck_env.vehicle.model import build_model

SCRIPT = Path(__file__).resolve().parents[1] / "scripts" / "export_mjcf.py"


def test_exported_mjcf_is_the_same_mechanism_and_says_it_has_no_water(tmp_path):
    """Export contract: the MJCF compiles in plain MuJoCo to the same bodies, joints,
    actuators, masses and joint ranges as duck_env's model (to MJCF's 6 digits), and
    carries a note that the water (drag, added mass, buoyancy) is not in it."""
    out = tmp_path / "duck.xml"
    subprocess.run([sys.executable, str(SCRIPT), "--out", str(out)], check=True,
                   capture_output=True)
    text = out.read_text()
    assert "no water" in text and "buoyancy" in text
    exported = mujoco.MjModel.from_xml_path(str(out))
    model, _ = build_model(DuckConfig())
    for field in ("nbody", "njnt", "nu", "nq", "nv", "ntendon", "neq"):
        assert getattr(exported, field) == getattr(model, field), field
    # MJCF holds numbers to 6 significant digits
    np.testing.assert_allclose(exported.body_mass, model.body_mass, rtol=1e-5)
    np.testing.assert_allclose(exported.jnt_range, model.jnt_range, rtol=1e-5)
