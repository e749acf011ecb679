"""Export the vehicle as MJCF for other tools (MuJoCo's simulate, dm_control, Isaac, ...).

    python scripts/export_mjcf.py --out duck_v1.xml            # DuckSwim-v1's vehicle
    python scripts/export_mjcf.py --v0 --out duck_v0.xml

What the file cannot carry: **the water.** Drag, circulation (lift), added mass and
buoyancy are computed by duck_env each substep (``duck_env.physics.hydro``, the compiled kernel)
and applied as generalized forces and as added inertia; MJCF has no element for them, so
in any other simulator the exported vehicle falls under gravity, its fins do not open or
fold, and nothing swims. The export also leaves out the servo drive's soft travel limit
(``duck_env.physics.servo``) and the constraint weights duck_env recalibrates with the added
mass. It carries the geometry, masses, joints, stops, gear coupling and the servos'
torque-speed actuators.
"""

from __future__ import annotations

import argparse
from pathlib import Path

from duck_env import DuckConfig
from duck_env.vehicle.model import build_spec

NOTE = ("Exported by duck_env (scripts/export_mjcf.py). It has no water: drag, lift, added "
        "mass and buoyancy are duck_env's, applied each substep, and this model alone sinks "
        "and does not swim. Nor does it have the servo drive's travel limit.")


def main(argv: list[str] | None = None) -> Path:
    parser = argparse.ArgumentParser(description=__doc__,
                                     formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--out", type=Path, default=Path("duck_env_vehicle.xml"))
    parser.add_argument("--v0", action="store_true", help="DuckSwim-v0's vehicle")
    args = parser.parse_args(argv)
    spec = build_spec(DuckConfig.v0() if args.v0 else DuckConfig())
    spec.modelname = "duck_env_vehicle"
    xml = spec.to_xml()
    header, _, body = xml.partition("\n")
    if not header.startswith("<mujoco"):
        header, body = "", xml
    args.out.write_text(f"{header}\n<!-- {NOTE} -->\n{body}" if header else
                        f"<!-- {NOTE} -->\n{xml}")
    print(f"wrote {args.out} ({NOTE})")
    return args.out


if __name__ == "__main__":
    main()
