"""Crazyswarm2's interface packages as the venv has them: exactly issue #19's names, fields and type hashes.

DDS matches a publisher and a subscriber only if the type names and the RIHS01 type hashes agree,
and the hash is a function of the fields. So the fields are written here from the issue's lists
(Crazyswarm2 main), the hashes computed from them by the REP-2011 rules (below, independent of
rosidl), and both compared with what the built packages (ours, or a real Crazyswarm2 workspace's)
report.
"""

from __future__ import annotations

import hashlib
import importlib
import json
from pathlib import Path

import pytest

# (package, interface) -> fields in .msg notation, in order (issue #19, "Facts").
MESSAGES = {
    ("crazyflie_interfaces", "FullState"): [
        ("header", "std_msgs/Header"), ("pose", "geometry_msgs/Pose"), ("twist", "geometry_msgs/Twist"),
        ("acc", "geometry_msgs/Vector3")],
    ("crazyflie_interfaces", "Position"): [
        ("header", "std_msgs/Header"), ("x", "float32"), ("y", "float32"), ("z", "float32"), ("yaw", "float32")],
    ("crazyflie_interfaces", "VelocityWorld"): [
        ("header", "std_msgs/Header"), ("vel", "geometry_msgs/Vector3"), ("yaw_rate", "float32")],
    ("crazyflie_interfaces", "Hover"): [
        ("header", "std_msgs/Header"), ("vx", "float32"), ("vy", "float32"), ("yaw_rate", "float32"),
        ("z_distance", "float32")],
    ("motion_capture_tracking_interfaces", "NamedPose"): [("name", "string"), ("pose", "geometry_msgs/Pose")],
    ("motion_capture_tracking_interfaces", "NamedPoseArray"): [
        ("header", "std_msgs/Header"), ("poses", "motion_capture_tracking_interfaces/NamedPose[]"),
        ("group_mask", "uint8"), ("remain_valid_millisecs", "uint32")],
}

# Request fields of the services the issue names (Crazyswarm2's srv/*.srv; every response is empty).
SERVICES = {
    "Takeoff": [("group_mask", "uint8"), ("height", "float32"), ("duration", "builtin_interfaces/Duration")],
    "Land": [("group_mask", "uint8"), ("height", "float32"), ("duration", "builtin_interfaces/Duration")],
    "GoTo": [("group_mask", "uint8"), ("relative", "bool"), ("goal", "geometry_msgs/Point"), ("yaw", "float32"),
             ("duration", "builtin_interfaces/Duration")],
    "NotifySetpointsStop": [("group_mask", "uint8"), ("remain_valid_millisecs", "uint32")],
}

# The common_interfaces types those messages nest (std_msgs, geometry_msgs, builtin_interfaces of Jazzy).
COMMON = {
    "std_msgs/Header": [("stamp", "builtin_interfaces/Time"), ("frame_id", "string")],
    "builtin_interfaces/Time": [("sec", "int32"), ("nanosec", "uint32")],
    "builtin_interfaces/Duration": [("sec", "int32"), ("nanosec", "uint32")],
    "geometry_msgs/Pose": [("position", "geometry_msgs/Point"), ("orientation", "geometry_msgs/Quaternion")],
    "geometry_msgs/Point": [("x", "float64"), ("y", "float64"), ("z", "float64")],
    "geometry_msgs/Quaternion": [("x", "float64"), ("y", "float64"), ("z", "float64"), ("w", "float64")],
    "geometry_msgs/Twist": [("linear", "geometry_msgs/Vector3"), ("angular", "geometry_msgs/Vector3")],
    "geometry_msgs/Vector3": [("x", "float64"), ("y", "float64"), ("z", "float64")],
}

# type_description_interfaces/msg/FieldType ids; an unbounded sequence adds 144.
FIELD_TYPE_ID = {"nested": 1, "uint8": 3, "int32": 6, "uint32": 7, "float32": 10, "float64": 11, "bool": 15,
                 "string": 17}
UNBOUNDED_SEQUENCE_OFFSET = 144
# How rosidl_generator_py's get_fields_and_field_types() spells the .msg types.
PY_TYPE = {"float32": "float", "float64": "double", "bool": "boolean", "uint8": "uint8", "uint32": "uint32",
           "int32": "int32", "string": "string"}


def _full_name(short: str) -> str:
    """``pkg/Name`` -> ``pkg/msg/Name``, the type name of type descriptions."""
    package, name = short.split("/")
    return f"{package}/msg/{name}"


# Full type name -> fields, every type above; a service's request and response are the types
# pkg/srv/<Name>_Request and _Response, and an empty one gets rosidl's placeholder member.
ALL_TYPES = {
    **{_full_name(f"{package}/{name}"): fields for (package, name), fields in MESSAGES.items()},
    **{_full_name(short): fields for short, fields in COMMON.items()},
    **{f"crazyflie_interfaces/srv/{name}_Request": fields for name, fields in SERVICES.items()},
    **{f"crazyflie_interfaces/srv/{name}_Response": [("structure_needs_at_least_one_member", "uint8")]
       for name in SERVICES},
}


def _field(name: str, msg_type: str) -> dict:
    sequence = msg_type.endswith("[]")
    base = msg_type[:-2] if sequence else msg_type
    nested = "/" in base
    type_id = FIELD_TYPE_ID["nested" if nested else base] + (UNBOUNDED_SEQUENCE_OFFSET if sequence else 0)
    return {"name": name, "type": {"type_id": type_id, "capacity": 0, "string_capacity": 0,
                                   "nested_type_name": _full_name(base) if nested else ""}}


def rihs01(type_name: str) -> str:
    """The RIHS01 hash of ``pkg/msg/Name`` (or ``pkg/srv/Name_Request``) from the field lists above (REP-2011).

    The hashed text is the JSON of ``{"type_description": {type_name, fields}, "referenced_type_descriptions":
    [...]}``, the references being every type nested at any depth, once each, sorted by name; default
    values are left out; separators ``", "`` and ``": "``, keys in that order.
    """
    referenced, frontier = {}, [type_name]
    while frontier:
        for _, msg_type in ALL_TYPES[frontier.pop()]:
            base = msg_type.removesuffix("[]")
            if "/" in base and _full_name(base) not in referenced:
                referenced[_full_name(base)] = [_field(*f) for f in ALL_TYPES[_full_name(base)]]
                frontier.append(_full_name(base))
    description = {
        "type_description": {"type_name": type_name, "fields": [_field(*f) for f in ALL_TYPES[type_name]]},
        "referenced_type_descriptions": [{"type_name": t, "fields": referenced[t]} for t in sorted(referenced)],
    }
    text = json.dumps(description, ensure_ascii=True, allow_nan=False, separators=(", ", ": "))
    return "RIHS01_" + hashlib.sha256(text.encode()).hexdigest()


def _py_type(msg_type: str) -> str:
    if msg_type.endswith("[]"):
        return f"sequence<{_py_type(msg_type[:-2])}>"
    return msg_type if "/" in msg_type else PY_TYPE[msg_type]


def _reported_hash(package: str, kind: str, name: str, type_name: str) -> str:
    """The hash the built package installed beside its .msg (share/<pkg>/<kind>/<name>.json)."""
    from ament_index_python.packages import get_package_share_directory

    path = Path(get_package_share_directory(package), kind, f"{name}.json")
    hashes = {h["type_name"]: h["hash_string"] for h in json.loads(path.read_text())["type_hashes"]}
    return hashes[type_name]


@pytest.fixture(autouse=True)
def _venv_ament_prefix(monkeypatch):
    # As bin/activate sets it: the venv first, then a sourced workspace's prefixes (a real Crazyswarm2).
    import os
    import sys

    monkeypatch.setenv("AMENT_PREFIX_PATH", ":".join(filter(None, [sys.prefix, os.environ.get("AMENT_PREFIX_PATH")])))


def test_the_hash_rules_reproduce_common_interfaces_hashes():
    # The rules checked on types whose hashes Jazzy's own wheels report.
    for short in ("std_msgs/Header", "geometry_msgs/Pose", "geometry_msgs/Twist"):
        package, name = short.split("/")
        assert rihs01(_full_name(short)) == _reported_hash(package, "msg", name, _full_name(short)), short


@pytest.mark.parametrize("package, name", sorted(MESSAGES))
def test_message_fields_in_order_and_type_hash(package, name):
    msg_class = getattr(importlib.import_module(f"{package}.msg"), name)
    expected = [(field, _py_type(msg_type)) for field, msg_type in MESSAGES[(package, name)]]
    assert list(msg_class.get_fields_and_field_types().items()) == expected
    type_name = f"{package}/msg/{name}"
    assert _reported_hash(package, "msg", name, type_name) == rihs01(type_name)


@pytest.mark.parametrize("name", sorted(SERVICES))
def test_service_fields_in_order_and_type_hashes(name):
    srv = getattr(importlib.import_module("crazyflie_interfaces.srv"), name)
    expected = [(field, _py_type(msg_type)) for field, msg_type in SERVICES[name]]
    assert list(srv.Request.get_fields_and_field_types().items()) == expected
    assert srv.Response.get_fields_and_field_types() == {}  # Python hides the placeholder member
    for part in ("Request", "Response"):
        type_name = f"crazyflie_interfaces/srv/{name}_{part}"
        assert _reported_hash("crazyflie_interfaces", "srv", name, type_name) == rihs01(type_name), part


@pytest.mark.node  # a DDS participant
def test_the_hash_on_the_wire_is_the_computed_one():
    # What DDS discovery announces (and matches endpoints on), read back from the graph.
    import rclpy

    from tests.harness import next_domain_id, release_domain_id

    domain_id = next_domain_id()
    context = rclpy.Context()
    rclpy.init(context=context, domain_id=domain_id)
    try:
        node = rclpy.create_node("hash_probe", context=context)
        for package, name in sorted(MESSAGES):
            topic = f"/hash_probe/{name}"
            node.create_publisher(getattr(importlib.import_module(f"{package}.msg"), name), topic, 1)
            (endpoint,) = node.get_publishers_info_by_topic(topic)
            assert str(endpoint.topic_type_hash) == rihs01(f"{package}/msg/{name}"), name
        node.destroy_node()
    finally:
        rclpy.shutdown(context=context)
        release_domain_id(domain_id)
