"""Process settings of the nodes: the ``cpus`` list, params/layout.yaml and node_container's arguments."""

from __future__ import annotations

import os

import pytest

from lingp_mpc_ros.errors import LingpError, ParameterError
from lingp_mpc_ros.launcher import LOCKSTEP_ROLES, group_into_processes, process_layout, process_of
from lingp_mpc_ros.nodes.common import parse_cpus
from lingp_mpc_ros.nodes.container import parse_node_specs


def test_cpus_parse_taskset_lists():
    usable = sorted(os.sched_getaffinity(0))
    first = usable[0]
    assert parse_cpus("") == frozenset()
    assert parse_cpus(str(first)) == {first}
    assert parse_cpus(f"{first}, {first}") == {first}
    if len(usable) >= 2 and usable[1] == first + 1:
        assert parse_cpus(f"{first}-{first + 1}") == {first, first + 1}


@pytest.mark.parametrize("text", ["a", "0-x", "1,,b"])
def test_malformed_cpus_are_named(text):
    with pytest.raises(ParameterError, match=f"parameter cpus={text!r}"):
        parse_cpus(text)


def test_unavailable_cores_are_named():
    beyond = max(os.sched_getaffinity(0)) + 1
    with pytest.raises(ParameterError, match=rf"cores \[{beyond}\] are not available"):
        parse_cpus(str(beyond))


def test_layout_groups_the_lockstep_roles_into_containers(tmp_path, monkeypatch):
    nodes = {role: (exe, [f"--{role}"]) for role, exe in (
        ("recorder", "recorder"), ("sim_bridge", "sim_bridge"), ("linearizer", "linearizer"),
        ("lower_controller", "mpc_controller"), ("mission", "mission"))}
    layout = {"lockstep": ("sim_bridge", "lower_controller")}
    processes = group_into_processes(nodes, layout)
    # The container takes its first role's place; its nodes keep their own arguments, in its order.
    assert list(processes) == ["recorder", "lockstep", "linearizer", "mission"]
    assert processes["lockstep"] == ("node_container", ["sim_bridge", "--sim_bridge", "::", "mpc_controller", "--lower_controller"])
    assert parse_node_specs(processes["lockstep"][1]) == [("sim_bridge", ["--sim_bridge"]), ("mpc_controller", ["--lower_controller"])]
    assert process_of("lower_controller", layout) == "lockstep" and process_of("mission", layout) == "mission"
    assert group_into_processes(nodes, {}) == nodes  # no containers: one process per node
    with pytest.raises(LingpError, match=r"container 'lockstep' hosts \['upper_controller'\], which this graph does not start"):
        group_into_processes(nodes, {"lockstep": ("sim_bridge", "upper_controller")})
    # The shipped layout names only known roles, each once.
    shipped = process_layout()
    assert all(set(roles) <= set(LOCKSTEP_ROLES) for roles in shipped.values())


@pytest.mark.parametrize("text, match", [
    ("containers: {a: [sim_bridge], b: [sim_bridge]}", "role 'sim_bridge' is already in container 'a'"),
    ("containers: {a: [recorder]}", "containers.a: role 'recorder': expected one of"),
    ("containers: {a: []}", "containers.a=\\[\\]: expected a non-empty list"),
    ("containers: [sim_bridge]", "containers=\\['sim_bridge'\\]: expected a mapping"),
])
def test_bad_layouts_are_named(tmp_path, text, match):
    path = tmp_path / "layout.yaml"
    path.write_text(text + "\n")
    with pytest.raises(LingpError, match=match):
        process_layout(path)


@pytest.mark.parametrize("argv, match", [
    (["recorder"], "node kind 'recorder': expected one of"),
    (["linearizer", "::"], "empty node entry"),
    ([], "empty node entry"),
])
def test_bad_container_arguments_are_named(argv, match):
    with pytest.raises(LingpError, match=match):
        parse_node_specs(argv)


@pytest.mark.skipif(len(os.sched_getaffinity(0)) < 2, reason="needs two usable cores")
def test_nodes_of_one_process_asking_for_different_cores_are_named(ros_graph):
    first, second = sorted(os.sched_getaffinity(0))[:2]
    run = ros_graph.run("node_container", "linearizer", "--ros-args", "-p", f"cpus:={first}", "::",
                        "mpc_controller", "--ros-args", "-r", "__ns:=/cf1", "-p", f"cpus:={second}")
    assert run.returncode == 2
    assert "nodes of one process ask for different cores" in run.stderr, run.stderr
