"""Our simulated trial beside MuJoCo's on a comparable scene, in one run (issue 17).

    bench/world_yardstick.py [--pairs 5] [--trials-per-food 5] [--demo-rate PATH]

Alternates, `--pairs` times: (A) `demo_rate 4ch N` — our world, both devices, observers, the
4ch law, operator and partner, every contact, 10 sub-steps of 0.1 ms per 1 ms period, run to
the end of each 7 s trial — and (B) MuJoCo stepping a scene of the same kind for 7 s at the
same 0.1 ms step: two 3-DoF arms (hinges with the Touch's joint inertias as armature and its
viscous friction), a spoon of five boxes on the slave's tip, a free fork held by a soft weld
to a moving hand (mocap), a free sphere of food, two plates with rims, a table; the arms track
a smooth path with position servos: the spoon rests on plate A with the food in it, the fork
presses on the food, the spoon carries it to plate B with the fork on it and sets it down.
Prints ms per 7 s trial for both and their ratio per pair, then the medians. MuJoCo's time
includes writing the servo targets once per 1 ms from Python (measured separately and
printed: about 1 % of it).

What the yardstick is not: the same physics. MuJoCo solves the contacts as a constrained
optimisation with its own soft-contact model; ours is penalty contacts on revolved profiles.
It answers "is our 0.1 ms world cheap for what it simulates", not "are they equal".

Needs `mujoco-core` in the venv (`make bench` installs the `bench` extra); exits 2 naming
what is missing otherwise.
"""

from __future__ import annotations

import argparse
import itertools
import math
import re
import statistics
import subprocess
import sys
import time
from pathlib import Path

STEP_S = 1e-4
PERIOD_STEPS = 10
TRIAL_S = 7.0

# Two Touch-sized arms: joint 1 about the vertical, joints 2 and 3 pitch; links 0.1325 m;
# per joint, armature = the identified inertia [kg m²] and damping = the viscous friction
# [N m s/rad] of Table I (`dynamics::DeviceParams::SLAVE` / `MASTER`).
SLAVE_INERTIA_KG_M2 = (2.71e-3, 3.08e-3, 1.07e-3)
MASTER_INERTIA_KG_M2 = (2.92e-3, 3.44e-3, 1.05e-3)
SLAVE_VISCOUS_N_M_S = 12.0e-3
MASTER_VISCOUS_N_M_S = 6.87e-3
L_M = 0.1325
SLAVE_BASE = (0.0, -0.05, 0.13)
PLATE_A = (0.19, -0.05)
PLATE_B = (0.15, 0.09)
# Spoon centre [x, y, z] and fork tip (the hand) at each waypoint time [s]: the food in the
# spoon resting on plate A, the fork comes down and presses on it, lift, carry to plate B,
# down, the fork lifts off, the spoon leaves.
REST_Z = 0.011
WAYPOINTS = [
    (0.0, (0.15, -0.05, REST_Z + 0.005), (0.15, -0.05, 0.08)),
    (0.5, (0.15, -0.05, REST_Z), (0.15, -0.05, 0.08)),
    (1.5, (0.15, -0.05, REST_Z), (0.15, -0.05, 0.038)),
    (2.5, (0.15, -0.05, REST_Z), (0.15, -0.05, 0.036)),
    (3.0, (0.15, -0.05, REST_Z + 0.03), (0.15, -0.05, 0.066)),
    (5.0, (0.13, 0.09, REST_Z + 0.03), (0.13, 0.09, 0.066)),
    (5.5, (0.13, 0.09, REST_Z), (0.13, 0.09, 0.036)),
    (6.0, (0.13, 0.09, REST_Z), (0.13, 0.09, 0.08)),
    (7.0, (0.13, 0.09, 0.06), (0.13, 0.09, 0.08)),
]

SCENE = """
<mujoco model="bilate-yardstick">
  <compiler angle="radian"/>
  <option timestep="{step}" gravity="0 0 -9.81" integrator="implicitfast"/>
  <default>
    <joint limited="true" range="-2.5 2.5"/>
    <geom friction="0.5 0.005 0.0001" solref="0.004 1" condim="3"/>
    <position kp="10" kv="0.3" ctrllimited="true" ctrlrange="-2.5 2.5"/>
  </default>
  <worldbody>
    <geom name="table" type="plane" size="0.5 0.5 0.01" pos="0 0 0"/>
    {plates}
    {arm_slave}
    {arm_master}
    <body name="food" pos="0.15 -0.05 0.035">
      <freejoint/>
      <geom type="sphere" size="0.012" mass="0.02" friction="0.6 0.005 0.0001"/>
    </body>
    <body name="fork" pos="0.15 -0.05 0.08">
      <freejoint/>
      <geom type="capsule" fromto="0 0 0 0 0 0.08" size="0.004" mass="0.03"/>
    </body>
    <body name="hand" mocap="true" pos="0.15 -0.05 0.08"/>
  </worldbody>
  <equality>
    <weld body1="hand" body2="fork" solref="0.02 1"/>
  </equality>
  <actuator>
    <position joint="s1"/><position joint="s2"/><position joint="s3"/>
    <position joint="m1"/><position joint="m2"/><position joint="m3"/>
  </actuator>
</mujoco>
"""


def plate_xml(name: str, x: float, y: float) -> str:
    """A plate: a flat disc and a rim of 12 capsules."""
    rim = []
    r = 0.06
    for k in range(12):
        a0, a1 = 2 * math.pi * k / 12, 2 * math.pi * (k + 1) / 12
        rim.append(
            f'<geom type="capsule" size="0.003" fromto="{r * math.cos(a0):.4f} '
            f'{r * math.sin(a0):.4f} 0.012 {r * math.cos(a1):.4f} {r * math.sin(a1):.4f} 0.012"/>'
        )
    return (
        f'<body name="{name}" pos="{x} {y} 0"><geom type="cylinder" size="0.06 0.005" '
        f'pos="0 0 0.005"/>{"".join(rim)}</body>'
    )


def arm_xml(
    prefix: str,
    y: float,
    inertia: tuple[float, float, float],
    viscous: float,
    spoon: bool,
) -> str:
    """A 3-DoF arm (base yaw, shoulder and elbow pitch), 0.1325 m links, a spoon on the slave,
    level where it scoops."""
    scoop = slave_ik(WAYPOINTS[1][1])
    level_rad = scoop[1] + scoop[2]
    tool = ""
    if spoon:
        tool = (
            f'<body name="spoon" pos="0.1325 0 0" euler="0 {-level_rad:.4f} 0">'
            '<geom type="box" size="0.016 0.016 0.001" mass="0.004"/>'
            '<geom type="box" size="0.016 0.001 0.006" pos="0 0.017 0.005" mass="0.001"/>'
            '<geom type="box" size="0.016 0.001 0.006" pos="0 -0.017 0.005" mass="0.001"/>'
            '<geom type="box" size="0.001 0.016 0.006" pos="0.017 0 0.005" mass="0.001"/>'
            '<geom type="box" size="0.001 0.016 0.006" pos="-0.017 0 0.005" mass="0.001"/>'
            "</body>"
        )
    return f"""
    <body name="{prefix}base" pos="0 {y} 0.13">
      <joint name="{prefix}1" type="hinge" axis="0 0 1" armature="{inertia[0]}"
             damping="{viscous}"/>
      <geom type="cylinder" size="0.02 0.01" mass="0.2" contype="0" conaffinity="0"/>
      <body name="{prefix}upper">
        <joint name="{prefix}2" type="hinge" axis="0 1 0" armature="{inertia[1]}"
               damping="{viscous}"/>
        <geom type="capsule" fromto="0 0 0 0.1325 0 0" size="0.006" mass="0.03"
              contype="0" conaffinity="0"/>
        <body name="{prefix}fore" pos="0.1325 0 0">
          <joint name="{prefix}3" type="hinge" axis="0 1 0" armature="{inertia[2]}"
                 damping="{viscous}"/>
          <geom type="capsule" fromto="0 0 0 0.1325 0 0" size="0.005" mass="0.02"
                contype="0" conaffinity="0"/>
          {tool}
        </body>
      </body>
    </body>"""


def scene() -> str:
    """The MJCF of the yardstick scene."""
    plates = plate_xml("plate_a", *PLATE_A) + plate_xml("plate_b", *PLATE_B)
    return SCENE.format(
        step=STEP_S,
        plates=plates,
        arm_slave=arm_xml(
            "s", -0.05, SLAVE_INERTIA_KG_M2, SLAVE_VISCOUS_N_M_S, spoon=True
        ),
        arm_master=arm_xml(
            "m", 0.35, MASTER_INERTIA_KG_M2, MASTER_VISCOUS_N_M_S, spoon=False
        ),
    )


def _min_jerk(u: float) -> float:
    u = min(max(u, 0.0), 1.0)
    return u * u * u * (10 - 15 * u + 6 * u * u)


def _along(t_s: float, which: int) -> tuple[float, float, float]:
    for (t0, *p0), (t1, *p1) in itertools.pairwise(WAYPOINTS):
        if t_s <= t1:
            s = _min_jerk((t_s - t0) / (t1 - t0))
            a, b = p0[which], p1[which]
            return tuple(x + s * (y - x) for x, y in zip(a, b, strict=True))
    return WAYPOINTS[-1][1 + which]


def slave_ik(p: tuple[float, float, float]) -> list[float]:
    """Joint angles putting the slave's forearm tip at `p` (elbow up)."""
    dx, dy, dz = p[0] - SLAVE_BASE[0], p[1] - SLAVE_BASE[1], SLAVE_BASE[2] - p[2]
    q1 = math.atan2(dy, dx)
    rho = math.hypot(dx, dy)
    c = (rho * rho + dz * dz - 2 * L_M * L_M) / (2 * L_M * L_M)
    q3 = math.acos(max(-1.0, min(1.0, c)))
    q2 = math.atan2(dz, rho) - math.atan2(math.sin(q3), 1 + math.cos(q3))
    # A hinge about +y turns +x towards -z, so positive joint 2 and 3 angles point down.
    return [q1, q2, q3]


def targets(t_s: float) -> tuple[list[float], list[float]]:
    """Servo targets of both arms at `t_s` (the master mirrors the slave) and the hand's
    position."""
    q = slave_ik(_along(t_s, 0))
    return q + q, list(_along(t_s, 1))


def start_pose(model, data) -> None:
    """Both arms at the plan's first pose, at rest."""
    q = slave_ik(WAYPOINTS[0][1])
    data.qpos[0:3] = q
    data.qpos[3:6] = q
    data.ctrl[:] = q + q


def run_mujoco(mujoco, trials: int) -> tuple[float, float]:
    """(ms per 7 s trial, of which Python's target writing [ms]) over `trials` trials."""
    model = mujoco.MjModel.from_xml_string(scene())
    data = mujoco.MjData(model)
    periods = round(TRIAL_S / (STEP_S * PERIOD_STEPS))
    plan = [targets(k * STEP_S * PERIOD_STEPS) for k in range(periods)]
    total = 0.0
    for _ in range(trials):
        mujoco.mj_resetData(model, data)
        start_pose(model, data)
        t0 = time.perf_counter()
        for ctrl, hand in plan:
            data.ctrl[:] = ctrl
            data.mocap_pos[0] = hand
            mujoco.mj_step(model, data, nstep=PERIOD_STEPS)
        total += time.perf_counter() - t0
    # The Python side alone: the same loop writing targets without stepping.
    t0 = time.perf_counter()
    for ctrl, hand in plan:
        data.ctrl[:] = ctrl
        data.mocap_pos[0] = hand
    python_ms = (time.perf_counter() - t0) * 1000
    return total * 1000 / trials, python_ms


def run_demo_rate(binary: Path, per_food: int) -> float:
    """Our ms per 7 s trial, as `demo_rate 4ch N` prints it."""
    out = subprocess.run(
        [str(binary), "4ch", str(per_food)], capture_output=True, text=True, check=True
    ).stdout
    found = re.search(r"\(([0-9.]+) ms per trial\)", out)
    if not found:
        raise RuntimeError(f"demo_rate printed no 'ms per trial': {out[-200:]!r}")
    return float(found.group(1))


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--pairs", type=int, default=5, help="A B pairs")
    ap.add_argument(
        "--trials-per-food", type=int, default=5, help="demo_rate trials per food"
    )
    ap.add_argument(
        "--mujoco-trials", type=int, default=3, help="MuJoCo 7 s trials per pair"
    )
    ap.add_argument(
        "--demo-rate",
        type=Path,
        default=Path("target/release/examples/demo_rate"),
        help="the demo_rate example binary",
    )
    args = ap.parse_args()
    try:
        import mujoco
    except ImportError:
        print(
            "world_yardstick: mujoco is not installed (make bench installs it)",
            file=sys.stderr,
        )
        return 2
    if not args.demo_rate.is_file():
        print(
            f"world_yardstick: {args.demo_rate}: no such file (cargo build --release "
            "-p sim_touch --example demo_rate)",
            file=sys.stderr,
        )
        return 2
    ours, theirs, ratios = [], [], []
    for i in range(args.pairs):
        a = run_demo_rate(args.demo_rate, args.trials_per_food)
        b, py_ms = run_mujoco(mujoco, args.mujoco_trials)
        ours.append(a)
        theirs.append(b)
        ratios.append(b / a)
        print(
            f"pair {i + 1}: ours {a:7.1f} ms  MuJoCo {mujoco.__version__} {b:8.1f} ms "
            f"(Python {py_ms:.1f} ms of it)  MuJoCo/ours {b / a:5.1f}x"
        )
    print(
        f"median: ours {statistics.median(ours):.1f} ms per 7 s trial "
        f"({TRIAL_S * 1000 / statistics.median(ours):.0f}x real time), MuJoCo "
        f"{statistics.median(theirs):.1f} ms, MuJoCo/ours {statistics.median(ratios):.1f}x"
    )
    return 0


if __name__ == "__main__":
    sys.exit(main())
