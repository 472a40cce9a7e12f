"""Shared pytest fixtures: the node harness and the real-data location."""

from __future__ import annotations

import os
from pathlib import Path

import pytest

from lingp_mpc_ros.cli import main

# Test processes and their children never discover beyond this host.
os.environ["ROS_AUTOMATIC_DISCOVERY_RANGE"] = "LOCALHOST"

REPO_ROOT = Path(__file__).resolve().parent.parent
# The project's shared data sit next to the checkout; a git worktree elsewhere names them with LINGP_REAL_DATA.
REAL_DATA = Path(os.environ.get("LINGP_REAL_DATA", REPO_ROOT.parent / "shared" / "data" / "real"))


def pytest_collection_modifyitems(items) -> None:
    # `node` marks every test that starts ROS 2 processes, so `pytest -m "not node"` is the fast
    # loop: all that use the ros_graph fixture, every test of a module that starts a graph
    # itself (it imports the harness's RosGraph, e.g. for a module-scoped flight), and the
    # modules that start processes otherwise (their own `pytestmark = pytest.mark.node`).
    from tests.harness import RosGraph

    for item in items:
        module = getattr(item, "module", None)
        if "ros_graph" in getattr(item, "fixturenames", ()) or getattr(module, "RosGraph", None) is RosGraph:
            item.add_marker(pytest.mark.node)


@pytest.fixture
def ros_graph(tmp_path):
    """Node processes plus an in-test probe node on a private DDS domain; all stopped at the end."""
    from tests.harness import RosGraph

    graph = RosGraph(log_dir=tmp_path)
    yield graph
    graph.close()


@pytest.fixture(scope="session")
def real_data_dir() -> Path:
    # The logs are part of the project's shared data; a missing copy is a broken setup, not a skip.
    assert REAL_DATA.is_dir(), f"real flight data expected at {REAL_DATA}"
    return REAL_DATA

def sim_yaml() -> dict:
    """params/sim.yaml's ``ros__parameters`` as the file states them (read with yaml, not through sim_bridge)."""
    import yaml

    with (REPO_ROOT / "params" / "sim.yaml").open(encoding="utf-8") as stream:
        return yaml.safe_load(stream)["/sim_bridge"]["ros__parameters"]


def vehicles_yaml() -> dict:
    """params/vehicles.yaml's ``ros__parameters`` as the file states them (read with yaml, not through the registry)."""
    import yaml

    with (REPO_ROOT / "params" / "vehicles.yaml").open(encoding="utf-8") as stream:
        return yaml.safe_load(stream)["/vehicles"]["ros__parameters"]


def run_cli(capsys, argv: list[str]) -> str:
    capsys.readouterr()
    code = main(argv)
    out = capsys.readouterr().out
    assert code == 0, out
    return out


@pytest.fixture(scope="session")
def collected(tmp_path_factory):
    """(collection dir, fitted model path) for preset realistic, seed 0."""
    import contextlib
    import io

    root = tmp_path_factory.mktemp("collect")
    buf = io.StringIO()
    with contextlib.redirect_stdout(buf):
        assert main(["collect", "--preset", "realistic", "--seed", "0", "--out", str(root)]) == 0
        assert main(["gp", "fit", "--data", str(root / "collect.mcap"), "--out", str(root / "model.npz")]) == 0
    return root, root / "model.npz", buf.getvalue()


@pytest.fixture(scope="session")
def swaps(collected, tmp_path_factory):
    """JSON outputs of ``lingp fly --json`` for linmpc and linmpc_lingp (realistic, dz 0.3, seed 0)."""
    import contextlib
    import io

    _, model, _ = collected
    out = {}
    for controller in ("linmpc", "linmpc_lingp"):
        d = tmp_path_factory.mktemp(controller)
        argv = ["fly", "--controller", controller, "--dz", "0.3", "--preset", "realistic", "--seed", "0", "--json",
                "--out", str(d)]
        if controller == "linmpc_lingp":
            argv += ["--gp", str(model)]
        buf = io.StringIO()
        with contextlib.redirect_stdout(buf):
            assert main(argv) == 0
        out[controller] = (buf.getvalue(), d)
    return out
