"""Everyday ``lingp`` commands, run as a user runs them, write nothing to stderr: no library
banner, no library warning. stdout must still carry the one JSON answer."""

from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path

REPO = Path(__file__).resolve().parents[2]


def run_lingp(*argv: str) -> subprocess.CompletedProcess:
    # A user's shell has no PYTHONWARNINGS; the default warning filters are what they see.
    env = {k: v for k, v in os.environ.items() if k != "PYTHONWARNINGS"}
    return subprocess.run([sys.executable, "-m", "lingp_mpc_ros.cli", *argv], capture_output=True, text=True,
                          env=env, cwd=REPO, timeout=900)


def test_fly_json_writes_only_its_json(tmp_path):
    run = run_lingp("fly", "--controller", "linmpc", "--dz", "0.3", "--preset", "realistic", "--seed", "0", "--json",
                    "--out", str(tmp_path))
    assert run.returncode == 0 and run.stderr == "", run.stderr
    assert json.loads(run.stdout)["controller"] == "linmpc"


def test_gp_fit_writes_only_its_json(collected, tmp_path):
    root, _, _ = collected
    model = tmp_path / "m.npz"
    run = run_lingp("gp", "fit", "--data", str(root / "collect.mcap"), "--out", str(model), "--num-inducing", "15")
    assert run.returncode == 0 and run.stderr == "", run.stderr
    assert json.loads(run.stdout)["out"] == str(model)
