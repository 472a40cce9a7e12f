"""Process placement settings of the nodes: the ``cpus`` list and params/placement.yaml."""

from __future__ import annotations

import os

import pytest

from lingp_mpc_ros.errors import LingpError, ParameterError
from lingp_mpc_ros.launcher import core_placement
from lingp_mpc_ros.nodes.common import parse_cpus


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


def test_placement_maps_roles_to_usable_cores(tmp_path, monkeypatch):
    usable = sorted(os.sched_getaffinity(0))
    (tmp_path / "placement.yaml").write_text("enabled: true\nmin_cores: 1\ncores:\n  sim_bridge: 0\n")
    monkeypatch.setenv("LINGP_PARAMS_DIR", str(tmp_path))
    assert core_placement() == {"sim_bridge": str(usable[0])}
    (tmp_path / "placement.yaml").write_text(f"enabled: true\nmin_cores: {len(usable) + 1}\ncores:\n  sim_bridge: 0\n")
    assert core_placement() == {}  # too few cores: nothing pinned
    (tmp_path / "placement.yaml").write_text("enabled: true\nmin_cores: 1\ncores:\n  sim_bridge: 3\n")
    with pytest.raises(LingpError, match="cores.sim_bridge=3"):
        core_placement()
    (tmp_path / "placement.yaml").write_text("enabled: false\nmin_cores: 1\ncores:\n  sim_bridge: 0\n")
    assert core_placement() == {}
