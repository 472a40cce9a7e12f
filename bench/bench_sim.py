"""Real-time factor of the in-process simulator with every effect on, for 1, 2, 8 and 16 drones.

Targets (issue 3): >= 50x real time for 2 drones and >= 5x for 16 drones at 240 Hz physics.
Each size runs ``--sim-seconds`` of simulated flight twice:

* ``motor``: every drone gets a squared-rotor-speed command each control step (the MPC path);
* ``pid``: every drone flies a position setpoint through the onboard PID.

The baseline, run in the same process, is bare PyBullet: the same number of boxes, one
force and one torque applied per body per step, no effect models. The printed ratio
``sim / bare`` separates our overhead from the machine's speed (the machine is shared).

Each figure is the best of ``--repeats`` runs, since other processes share the machine. On a
loaded machine wall-clock ratios still swing (bare and sim run at different moments), so the
``cpu motor/bare`` column is the same ratio in process CPU time (``time.process_time``), which
waiting for a core does not inflate.

The simulator runs its effects on the path params/sim.yaml selects (``physics_kernel``: the
compiled kernel where the host has ``cc``, sim_bridge/kernel.py); the last column,
``cpu numpy/bare``, is the motor run on the numpy path (the reference) in the same process.

Run: ``.venv/bin/python bench/bench_sim.py [--sim-seconds 10] [--repeats 3]``
"""

from __future__ import annotations

import argparse
import time

import numpy as np

from sim_bridge.commands import SetpointCommand
from sim_bridge.config import load_sim_config
from sim_bridge.pybullet_quiet import pybullet as pb
from sim_bridge.swarm_sim import Scenario, SwarmSim

ALL_EFFECTS_ON = {
    "physics_rate_hz": 240.0,
    "control_rate_hz": 120.0,
    "effects": {
        "downwash": {"enabled": True, "preset": "realistic"},
        "ground_effect": {"enabled": True},
        "rotor_drag": {"enabled": True},
        "thrust_scale": {"enabled": True, "scale": 0.97, "scale_std": 0.02, "sag_per_s": 0.002},
        "mass_offset": {"enabled": True, "offset_kg": 0.001, "offset_std_kg": 0.0005},
        "wind": {"enabled": True, "velocity_mps": [0.5, 0.2, 0.0], "frame_drag_n_per_mps": 0.005},
    },
    "mocap": {"enabled": True, "rate_hz": 120.0, "latency_s": 0.0125, "position_std_m": 0.0005,
              "angle_std_rad": 0.002, "dropout_prob": 0.02},
    "onboard_estimate": {"position_std_m": 0.001, "velocity_std_mps": 0.005, "attitude_std_rad": 0.002,
                         "rate_std_radps": 0.01},
}


def swarm_positions(n: int) -> dict[str, tuple[float, float, float]]:
    """Pairs stacked 0.4 m apart (so downwash acts), pairs 0.5 m apart on a line."""
    return {f"cf{i + 1}": (0.5 * (i // 2), 0.0, 1.0 + 0.4 * (i % 2)) for i in range(n)}


def run_sim(n: int, sim_seconds: float, mode: str, physics_kernel: str = "auto") -> tuple[float, float]:
    """(wall-clock, CPU-time) real-time factor of the simulator on the effects path ``physics_kernel``."""
    starts = swarm_positions(n)
    drones = {name: {"model": "cf2x", "start_position_m": list(p)} for name, p in starts.items()}
    config = load_sim_config(overrides={**ALL_EFFECTS_ON, "drones": drones, "physics_kernel": physics_kernel})
    with SwarmSim(config) as sim:
        sim.reset(Scenario(hover_start=True), seed=1)
        hover = np.full(4, config.drones[0].params.hover_rotor_speed_radps ** 2)
        steps = int(round(sim_seconds * config.control_rate_hz))
        if mode == "motor":
            commands = {name: hover for name in starts}
        else:
            commands = {name: SetpointCommand(np.array(p)) for name, p in starts.items()}
        t0, c0 = time.perf_counter(), time.process_time()
        for _ in range(steps):
            sim.step(commands)
        wall, cpu = time.perf_counter() - t0, time.process_time() - c0
        return sim.time_s / wall, sim.time_s / cpu


def run_bare(n: int, sim_seconds: float, physics_hz: float = 240.0) -> tuple[float, float]:
    """(wall-clock, CPU-time) real-time factor of bare PyBullet."""
    c = pb.connect(pb.DIRECT)
    try:
        pb.setGravity(0, 0, -9.81, physicsClientId=c)
        pb.setTimeStep(1.0 / physics_hz, physicsClientId=c)
        pb.createMultiBody(0.0, pb.createCollisionShape(pb.GEOM_PLANE, physicsClientId=c), physicsClientId=c)
        ids = []
        for name, p in swarm_positions(n).items():
            shape = pb.createCollisionShape(pb.GEOM_BOX, halfExtents=[0.046, 0.046, 0.015], physicsClientId=c)
            ids.append(pb.createMultiBody(0.027, shape, basePosition=list(p), physicsClientId=c))
        force = [0.0, 0.0, 0.027 * 9.81]
        steps = int(round(sim_seconds * physics_hz))
        t0, c0 = time.perf_counter(), time.process_time()
        for _ in range(steps):
            for bid in ids:
                pos, _ = pb.getBasePositionAndOrientation(bid, physicsClientId=c)
                pb.getBaseVelocity(bid, physicsClientId=c)
                pb.applyExternalForce(bid, -1, force, pos, pb.WORLD_FRAME, physicsClientId=c)
                pb.applyExternalTorque(bid, -1, [0.0, 0.0, 0.0], pb.WORLD_FRAME, physicsClientId=c)
            pb.stepSimulation(physicsClientId=c)
        return steps / physics_hz / (time.perf_counter() - t0), steps / physics_hz / (time.process_time() - c0)
    finally:
        pb.disconnect(physicsClientId=c)


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--sim-seconds", type=float, default=10.0)
    parser.add_argument("--sizes", type=int, nargs="+", default=[1, 2, 8, 16])
    parser.add_argument("--repeats", type=int, default=3, help="best of this many runs (the machine is shared)")
    args = parser.parse_args()
    def best(fn, *a):
        """Best wall and best CPU real-time factor over the repeats."""
        runs = [fn(*a) for _ in range(args.repeats)]
        return max(r[0] for r in runs), max(r[1] for r in runs)

    targets = {2: 50.0, 16: 5.0}
    with SwarmSim(load_sim_config()) as probe:
        path = probe.physics_kernel
    print(f"real-time factor, all effects on, physics 240 Hz, control 120 Hz, {args.sim_seconds:g} s simulated, "
          f"best of {args.repeats}, effects path {path}")
    print(f"{'drones':>6} {'bare pybullet':>14} {'sim motor':>10} {'sim pid':>9} {'motor/bare':>11} {'target':>7} "
          f"{'cpu motor/bare':>14} {'cpu numpy/bare':>14}")
    for n in args.sizes:
        bare, bare_cpu = best(run_bare, n, args.sim_seconds)
        motor, motor_cpu = best(run_sim, n, args.sim_seconds, "motor")
        pid, _ = best(run_sim, n, args.sim_seconds, "pid")
        _, numpy_cpu = best(run_sim, n, args.sim_seconds, "motor", "numpy")
        target = targets.get(n)
        verdict = "" if target is None else (f">={target:g} " + ("ok" if motor >= target else "MISSED"))
        print(f"{n:>6} {bare:>13.1f}x {motor:>9.1f}x {pid:>8.1f}x {motor / bare:>11.3f} {verdict:>7} "
              f"{motor_cpu / bare_cpu:>14.3f} {numpy_cpu / bare_cpu:>14.3f}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
