"""Experiment sweeps: grids of pure, cached cells run in-process or on Dask (issue 16)."""

from lingp_mpc_ros.sweep.cell import Cell
from lingp_mpc_ros.progress import Progress
from lingp_mpc_ros.sweep.options import SweepOptions, add_sweep_options, sweep_options
from lingp_mpc_ros.sweep.runner import run_sweep

__all__ = ["Cell", "Progress", "SweepOptions", "add_sweep_options", "run_sweep", "sweep_options"]
