"""Benchmark: the node graph in lockstep, 2, 3 and 5 drones at 100 Hz control (issues #6, #13).

Flies the swap through separate processes (bridge, estimator with a fitted model,
linearizer, two controllers, mission, recorder) and reads the recorder's bag:

- real-time factor = sim time flown / wall time (from the DDS source timestamps of /clock);
- pose -> command latency = source timestamp of /cf1/cmd_motors answering tick k minus that
  of /cf1/odom of tick k (the bridge publishes the odometry, the controller answers it);
- CPU per tick of the bridge's process (the lockstep's container with the default layout),
  sampled from /proc during the flight: moved less than the wall time by other jobs' load;

and, as the baseline in the same run, the real-time factor, CPU per tick and median controller
step of the in-process runner on the same plan (the ratios show what the processes and DDS
cost; latency over that step: the target is <= 1.5x). Flown twice: with the nodes
grouped as params/layout.yaml says (the default of `lingp demo` and the tests), and with one
process per node. Targets: >= 2x real time and a median latency <= 2 ms.

Then the swarm graph (every drone its own LinMPC-LinGP controller with every other drone as a
neighbour, params/layout.yaml grouping) for 3 drones (``swap_sss``) and 5 drones
(``k_over_one`` with k = 4: a copy of params/ with that one value changed, LINGP_PARAMS_DIR),
each with its real-time factor and wall time per tick.

    .venv/bin/python bench/bench_graph.py [--model model.npz] [--pair-only]
"""

from __future__ import annotations

import argparse
import contextlib
import io
import sys
import tempfile
import time
from pathlib import Path

import atexit
import os
import shutil
import threading

import numpy as np
import yaml

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))
# Before the package reads any parameter file: the 5-drone row is k_over_one with k = 4.
_PARAMS = Path(tempfile.mkdtemp(prefix="bench_graph_params_"))
atexit.register(shutil.rmtree, _PARAMS, ignore_errors=True)
shutil.copytree(ROOT / "params", _PARAMS, dirs_exist_ok=True)
_planner = yaml.safe_load((_PARAMS / "planner.yaml").read_text())
_planner["/planner"]["ros__parameters"]["scenarios"]["k_over_one"]["k"] = 4
(_PARAMS / "planner.yaml").write_text(yaml.safe_dump(_planner))
os.environ["LINGP_PARAMS_DIR"] = str(_PARAMS)

from lingp_mpc_ros.bag import read_messages  # noqa: E402
from lingp_mpc_ros.bag.reader import decode_messages  # noqa: E402
from lingp_mpc_ros.cli import main as lingp  # noqa: E402
from lingp_mpc_ros.experiments.runner import run_flight  # noqa: E402
from lingp_mpc_ros.gp.model import GPModel  # noqa: E402
from tests.harness import RosGraph  # noqa: E402
from lingp_mpc_ros.launcher import process_layout, process_of  # noqa: E402
from tests.nodes.graph import FLY, LOWER, PLANNER, UPPER, mission_plan, start_graph, stop_recording  # noqa: E402


def stamped_publish_times(bag: Path, topic: str) -> dict[int, int]:
    """header/clock stamp (ns) -> publish time (ns, DDS source timestamp)."""
    out = {}
    for message, msg in decode_messages(read_messages(bag, topics=[topic])):
        stamp = msg.clock if hasattr(msg, "clock") else msg.header.stamp
        out.setdefault(stamp.sec * 1_000_000_000 + stamp.nanosec, message.publish_time_ns)
    return out


class CpuSampler:
    """CPU time (s, user + system, all threads) of a process against the wall clock, sampled by
    a thread every ``period_s``: the CPU one stretch of its life took, whatever else ran."""

    def __init__(self, pid: int, period_s: float = 0.05) -> None:
        self.pid, self.period_s = pid, period_s
        self.samples: list[tuple[int, float]] = []  # (time.time_ns(), CPU s)
        self._stop = threading.Event()
        self._thread = threading.Thread(target=self._run, daemon=True)
        self._thread.start()

    def _run(self) -> None:
        while not self._stop.is_set():
            try:
                fields = Path(f"/proc/{self.pid}/stat").read_text().rsplit(")", 1)[1].split()
            except OSError:
                return  # the process has exited
            self.samples.append((time.time_ns(), (int(fields[11]) + int(fields[12])) / os.sysconf("SC_CLK_TCK")))
            self._stop.wait(self.period_s)

    def stop(self) -> None:
        self._stop.set()
        self._thread.join()

    def cpu_s(self, t0_ns: int, t1_ns: int) -> float:
        """CPU s between two ``time.time_ns()`` instants (interpolated between samples)."""
        wall_ns, cpu = np.array(self.samples).T
        return float(np.interp(t1_ns, wall_ns, cpu) - np.interp(t0_ns, wall_ns, cpu))


def fly_graph(tmp: Path, model: Path, layout: dict[str, tuple[str, ...]], name: str) -> dict[str, float | np.ndarray]:
    """One lockstep swap through the graph grouped as ``layout``; the figures of its bag."""
    (tmp / name).mkdir()
    graph = RosGraph(log_dir=tmp / name)
    bag = tmp / f"{name}.mcap"
    plan = mission_plan()
    try:
        procs = start_graph(graph, tmp, model, bag, layout=layout)
        # The bridge's process: with the default layout, the lockstep's.
        sampler = CpuSampler(procs[process_of("sim_bridge", layout)].popen.pid)
        assert procs["mission"].popen.wait(timeout=600) == 0, procs["mission"].output()
        sampler.stop()
        stop_recording(procs, layout)
    finally:
        graph.close()
    clock = stamped_publish_times(bag, "/clock")
    odom = stamped_publish_times(bag, f"/{LOWER}/odom")
    cmd = stamped_publish_times(bag, f"/{LOWER}/cmd_motors")
    upper_cmd = stamped_publish_times(bag, f"/{UPPER}/cmd_position")
    # The flight proper: from the tick after the first answered one (tick 0's /clock goes out
    # at start-up, seconds before the mission releases the controllers) to the planned end.
    t_first = sorted(cmd)[1]
    t_last = min(max(cmd), int(plan.duration_s * 1e9))
    ticks = sorted(k for k in clock if t_first <= k < t_last)
    on_lingp = np.array([k % round(1e9 / FLY.linearizer.rate_hz) == 0 for k in ticks[:-1]])
    tick_ms = np.diff([clock[k] for k in ticks]) * 1e-6
    return {
        "sim_s": (t_last - t_first) * 1e-9,
        "wall_s": (clock[t_last] - clock[t_first]) * 1e-9,
        "bridge_cpu_s": sampler.cpu_s(clock[t_first], clock[t_last]), "load": load_average(),
        "latency_ms": np.array([(cmd[k] - odom[k]) * 1e-6 for k in cmd if k in odom and t_first <= k <= t_last]),
        "upper_ms": np.array([(upper_cmd[k] - odom[k]) * 1e-6 for k in upper_cmd if k in odom and t_first <= k <= t_last]),
        # Bridge turnaround: last answer of tick k -> /clock of tick k+1 (stepping and publishing).
        "turnaround_ms": np.array([(clock[b] - max(cmd.get(a, 0), upper_cmd.get(a, 0))) * 1e-6
                                   for a, b in zip(ticks[:-1], ticks[1:]) if a in cmd and a in upper_cmd]),
        "tick_ms": tick_ms, "lingp_tick_ms": tick_ms[on_lingp], "other_tick_ms": tick_ms[~on_lingp],
    }


def fly_swarm(tmp: Path, model: Path, scenario: str) -> dict[str, float | np.ndarray]:
    """One lockstep swap of ``scenario`` through the graph (params/layout.yaml); its figures."""
    name = f"swarm_{scenario}"
    (tmp / name).mkdir()
    graph = RosGraph(log_dir=tmp / name)
    bag = tmp / f"{name}.mcap"
    plan = mission_plan(scenario)
    try:
        procs = start_graph(graph, tmp, model, bag, scenario=scenario)
        assert procs["mission"].popen.wait(timeout=900) == 0, procs["mission"].output()
        stop_recording(procs)
    finally:
        graph.close()
    clock = stamped_publish_times(bag, "/clock")
    cmd = stamped_publish_times(bag, f"/{next(iter(plan.tracks))}/cmd_motors")
    t_first = sorted(cmd)[1]  # as in fly_graph: the flight proper
    t_last = min(max(cmd), int(plan.duration_s * 1e9))
    ticks = sorted(k for k in clock if t_first <= k < t_last)
    return {"drones": len(plan.tracks), "sim_s": (t_last - t_first) * 1e-9, "wall_s": (clock[t_last] - clock[t_first]) * 1e-9,
            "tick_ms": np.diff([clock[k] for k in ticks]) * 1e-6}


def fly_in_process(model: Path) -> dict[str, float]:
    """The baseline: the same plan through the in-process runner; its real-time factor, CPU per
    tick (ms, this process) and the lower drone's median controller step (ms, wall)."""
    plan = mission_plan()
    wall0, cpu0 = time.perf_counter(), time.process_time()
    result = run_flight(plan, "linmpc_lingp", "realistic", seed=0, gp_model=GPModel.load(model))
    wall_s, cpu_s = time.perf_counter() - wall0, time.process_time() - cpu0
    ticks = round(plan.duration_s / PLANNER.control_period_s)
    lower = result.log.names.index(LOWER)
    return {"rtf": plan.duration_s / wall_s, "cpu_ms_per_tick": 1e3 * cpu_s / ticks,
            "step_ms": 1e3 * float(np.median(result.log.step_time_s[:, lower]))}


def load_average() -> str:
    return Path("/proc/loadavg").read_text().split()[0]


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--model", help="GP model (.npz); default: fly a collection and fit one")
    parser.add_argument("--pair-only", action="store_true", help="only the pair's rows (no 3- and 5-drone swarms)")
    args = parser.parse_args()
    layouts = {"params/layout.yaml": process_layout(), "one process per node": {}}
    with tempfile.TemporaryDirectory() as tmp:
        tmp = Path(tmp)
        model = Path(args.model) if args.model else None
        if model is None:
            with contextlib.redirect_stdout(io.StringIO()):
                assert lingp(["collect", "--preset", "realistic", "--seed", "0", "--out", str(tmp)]) == 0
                assert lingp(["gp", "fit", "--data", str(tmp / "collect.mcap"), "--out", str(tmp / "model.npz")]) == 0
            model = tmp / "model.npz"
        inproc = fly_in_process(model)
        inproc_load = load_average()
        figures = {name: fly_graph(tmp, model, layout, f"graph{i}") for i, (name, layout) in enumerate(layouts.items())}
        swarms = {} if args.pair_only else {scenario: fly_swarm(tmp, model, scenario) for scenario in ("swap_sss", "k_over_one")}
    inproc_rtf = inproc["rtf"]
    print(f"in-process runner (baseline): {inproc_rtf:.2f}x real time; CPU {inproc['cpu_ms_per_tick']:.2f} ms per tick, "
          f"controller step median {inproc['step_ms']:.3f} ms (load {inproc_load})")
    for name, f in figures.items():
        rtf = f["sim_s"] / f["wall_s"]
        ticks = f["sim_s"] / PLANNER.control_period_s
        print(f"graph, lockstep, 2 drones at 100 Hz, {name} {dict(layouts[name])}:")
        print(f"  {rtf:.2f}x real time ({f['sim_s']:.2f} s sim in {f['wall_s']:.2f} s); "
              f"{rtf / inproc_rtf:.3f} of the baseline   [target >= 2x]; the bridge's process: CPU "
              f"{1e3 * f['bridge_cpu_s'] / ticks:.2f} ms per tick, {f['bridge_cpu_s'] / f['wall_s']:.2f} of a core (load {f['load']})")
        print(f"  wall time per tick: mean {f['tick_ms'].mean():.2f} ms, median {np.median(f['tick_ms']):.2f} ms; "
              f"ticks with a new LinGP {f['lingp_tick_ms'].mean():.2f} ms, the others {f['other_tick_ms'].mean():.2f} ms")
        latency = f["latency_ms"]
        print(f"  odom -> cmd_motors latency: median {np.median(latency):.3f} ms, p95 {np.percentile(latency, 95):.3f} ms "
              f"over {latency.size} ticks   [target median <= 2 ms]; "
              f"{np.median(latency) / inproc['step_ms']:.2f}x the in-process step   [target <= 1.5x]")
        print(f"  upper drone (PID setpoint) odom -> cmd_position: median {np.median(f['upper_ms']):.3f} ms; "
              f"bridge turnaround (last answer -> next /clock): median {np.median(f['turnaround_ms']):.3f} ms")
    for scenario, f in swarms.items():
        rtf = f["sim_s"] / f["wall_s"]
        print(f"graph, lockstep, {f['drones']} drones at 100 Hz ({scenario}, every drone LinMPC-LinGP), "
              f"params/layout.yaml: {rtf:.2f}x real time ({f['sim_s']:.2f} s sim in {f['wall_s']:.2f} s); "
              f"wall time per tick: mean {f['tick_ms'].mean():.2f} ms, median {np.median(f['tick_ms']):.2f} ms")


if __name__ == "__main__":
    main()
