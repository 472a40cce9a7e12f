"""Message converters: round trips through the real rclpy message classes and through
BagWriter.write_object + rosbags (an independent CDR reader); frames against hand-worked truth."""

from __future__ import annotations

import functools

import numpy as np
import pytest

from lingp_mpc_ros import interfaces as itf
from lingp_mpc_ros.bag import BagWriter
from lingp_mpc_ros.gp.kernels import RationalQuadratic
from lingp_mpc_ros.gp.lingp import linearize
from lingp_mpc_ros.errors import DataError
from lingp_mpc_ros.gp.model import GPModel
from lingp_mpc_ros.gp.swarm_model import SwarmForceModel

RNG = np.random.default_rng(7)


def _model() -> GPModel:
    z = RNG.uniform(-0.3, 0.5, size=(12, 3))
    s = RNG.normal(size=(12, 12))
    return GPModel(RationalQuadratic(4e-3, [0.08, 0.1, 0.3], 1.7), z, RNG.normal(size=12) * 0.01,
                   0.5 * (s + s.T) * 1e-3, 1.6e-5, 2, 3, "sparse")


def _messages():
    """(topic kind, ROS type, message dict, reader returning comparable numbers)."""
    x = np.array([0.1, -0.2, 1.1, 0.05, -0.03, 0.7, 0.3, -0.1, 0.2, 0.4, -0.5, 0.6])
    track = itf.ReferenceTrack.from_samples(1.5, 0.01, RNG.normal(size=(7, 9)), yaw_rad=0.2)
    model = _model()
    lg = itf.StampedLinGP(2.3, "cf1", True, "", 3, itf.lingp_terms(["cf2"], [linearize(model, [0.02, 0.0, 0.3])]))
    status = itf.ControllerStatus(4.25, "cf1", "linmpc_lingp", np.array([0.01, -0.02, 0.003]), 3.1e-4, 17, True,
                                  "solved", True, 0.05, itf.FAILSAFE_NONE, "")
    return [
        ("clock", itf.clock_msg(12.345678901), itf.clock_from_msg, 12.345678901),
        ("pose", itf.pose_msg(0.5, [1.0, 2.0, 3.0], [0.0, 0.0, 0.38268343, 0.92387953]), itf.pose_from_msg, None),
        ("odom", itf.odometry_from_state(0.75, "cf1", x), lambda m: itf.state_from_odometry(m)[1], x),
        ("cmd_motors", itf.motor_command_msg(1.0, "cf1", [1.9e6, 2.0e6, 2.1e6, 2.2e6]),
         lambda m: itf.motor_command_from_msg(m)[1], np.array([1.9e6, 2.0e6, 2.1e6, 2.2e6])),
        ("cmd_position", itf.position_setpoint_msg(1.0, [1, 2, 3], [0.1, 0.2, 0.3], [0, 0, 1], 0.5),
         lambda m: itf.position_setpoint_from_msg(m)[1], np.array([1, 2, 3, 0.1, 0.2, 0.3, 0, 0, 1, 0.5])),
        ("reference", itf.trajectory_reference_msg(track), lambda m: itf.trajectory_reference_from_msg(m).points,
         track.points),
        ("lingp", itf.lingp_msg(lg), lambda m: _lingp_numbers(itf.lingp_from_msg(m)), _lingp_numbers(lg)),
        ("status", itf.status_msg(status), lambda m: _status_numbers(itf.status_from_msg(m)), _status_numbers(status)),
        ("gp_model", itf.force_model_msg(_swarm(), 3.0, n_samples=42),
         lambda m: _swarm_numbers(itf.force_model_from_msg(m)), _swarm_numbers(_swarm())),
    ]


@functools.lru_cache(maxsize=1)
def _swarm() -> SwarmForceModel:
    """Two type-pair components (the second another model), refit counter 4; the same on every call."""
    return SwarmForceModel({("cf2x", "cf2x"): _model(), ("cf2x", "cf21_parrot"): _model()}, model_version=4)


def _swarm_numbers(swarm: SwarmForceModel) -> np.ndarray:
    """Version, then per component (in order) its pair's index and its predictive mean and variance at PROBE."""
    keys = [("cf2x", "cf2x"), ("cf2x", "cf21_parrot")]
    assert swarm.keys == keys
    return np.concatenate([[swarm.model_version]] + [np.concatenate(swarm.components[k].predict(PROBE))
                                                      for k in keys])


PROBE = RNG.uniform(-0.3, 0.5, size=(20, 3))


def _lingp_numbers(v: itf.StampedLinGP) -> np.ndarray:
    t = v.terms[0]
    return np.concatenate([[v.t_s, float(v.valid), v.model_version], t.d0_m, t.d_matrix_n_per_m.ravel(), t.c_n,
                           t.mean_n, t.std_n])


def _status_numbers(s: itf.ControllerStatus) -> np.ndarray:
    return np.concatenate([[s.t_s, s.solve_time_s, s.iterations, s.solver_success, s.lingp_used, s.lingp_age_s,
                            s.failsafe], s.tracking_error_m])


def _ros_class(type_name: str):
    import importlib

    pkg, _, name = type_name.split("/")
    return getattr(importlib.import_module(f"{pkg}.msg"), name)


@pytest.mark.parametrize("case", _messages(), ids=lambda c: c[0])
def test_round_trip_through_rclpy_message_classes(case):
    kind, msg, read, truth = case
    ros_msg = itf.fill_ros_message(_ros_class(itf.TYPES[kind])(), msg)
    got = read(ros_msg)
    if truth is None:  # pose: compare against the dict reading
        truth = np.concatenate([[read(msg)[0]], *read(msg)[1:]])
        got = np.concatenate([[got[0]], *got[1:]])
    np.testing.assert_allclose(np.asarray(got, dtype=float), np.asarray(truth, dtype=float), rtol=1e-12, atol=1e-12)


def test_round_trip_through_bag_and_rosbags(tmp_path):
    from rosbags.highlevel import AnyReader

    cases = _messages()
    path = tmp_path / "all.mcap"
    with BagWriter(path) as bag:
        for kind, msg, _, _ in cases:
            topic = "/clock" if kind == "clock" else "/gp/model" if kind == "gp_model" else itf.drone_topic("cf1", kind)
            bag.write_object(topic, itf.TYPES[kind], msg, 1000)
    decoded = {}
    with AnyReader([path]) as reader:
        for conn, _, raw in reader.messages():
            decoded[conn.topic.rsplit("/", 1)[-1]] = (conn.msgtype, reader.deserialize(raw, conn.msgtype))
    for kind, msg, read, truth in cases:
        key = "model" if kind == "gp_model" else kind
        msgtype, obj = decoded[key]
        assert msgtype == itf.TYPES[kind]
        got = read(obj)
        if truth is None:
            truth = np.concatenate([[read(msg)[0]], *read(msg)[1:]])
            got = np.concatenate([[got[0]], *got[1:]])
        np.testing.assert_allclose(np.asarray(got, dtype=float), np.asarray(truth, dtype=float), rtol=1e-12,
                                   atol=1e-12, err_msg=kind)


def test_odometry_twist_is_in_the_body_frame():
    # Yawed +90 deg, flying along world +x: the body x axis points along world +y, so in the
    # body frame the drone moves along -y (hand-worked).
    x = np.zeros(12)
    x[5] = np.pi / 2
    x[6] = 1.5
    msg = itf.odometry_from_state(0.0, "cf1", x)
    lin = msg["twist"]["twist"]["linear"]
    np.testing.assert_allclose([lin["x"], lin["y"], lin["z"]], [0.0, -1.5, 0.0], atol=1e-12)
    assert msg["header"]["frame_id"] == "world" and msg["child_frame_id"] == "cf1"


def test_gp_model_message_maps_the_dict_one_to_one_and_back():
    model = _model()
    d = model.to_dict()
    msg = itf.gp_model_msg(model, 1.0, n_samples=5)
    assert msg["version"] == 3 and msg["approximation"] == "dtc" and msg["outputs"] == ["z"]
    np.testing.assert_allclose(msg["hyperparameters"], np.exp(d["log_hyperparameters"]), rtol=1e-15)
    back = itf.gp_model_dict_from_msg(msg)
    assert set(back) == set(d)
    for key, value in d.items():
        if isinstance(value, np.ndarray):
            np.testing.assert_allclose(back[key], value, rtol=1e-13, atol=1e-300, err_msg=key)
        else:
            assert back[key] == value, key


def test_lingp_affine_for_keeps_the_predicted_neighbour_and_folds_the_others():
    model = _model()
    a, b = linearize(model, [0.0, 0.0, 0.3]), linearize(model, [0.2, 0.1, 0.4])
    v = itf.StampedLinGP(0.0, "cf1", True, "", 3, itf.lingp_terms(["cf2", "cf3"], [a, b]))
    d_mat, c = v.affine_for("cf2")
    d = np.array([0.01, -0.02, 0.31])
    # Force = cf2's affine model at d plus cf3's force at its own linearization point.
    np.testing.assert_allclose(d_mat @ d + c, a.force_n(d) + b.force_n(b.d0_m[0]), rtol=1e-12, atol=1e-15)


def test_force_model_survives_rclpy_serialization_with_its_type_pairs():
    from lingp_mpc_msgs.msg import GPForceModel
    from rclpy.serialization import deserialize_message, serialize_message

    swarm = _swarm()
    msg = itf.force_model_msg(swarm, 2.5, n_samples=300)
    back = deserialize_message(serialize_message(itf.fill_ros_message(GPForceModel(), msg)), GPForceModel)
    assert (back.version, back.n_samples, len(back.components)) == (4, 300, 2)
    assert [(c.receiver_type, c.source_type) for c in back.components] == swarm.keys
    got = itf.force_model_from_msg(back)
    # Weights and supports are copied; hyper-parameters go through exp/log: a few ulp.
    np.testing.assert_allclose(_swarm_numbers(got), _swarm_numbers(swarm), rtol=1e-12, atol=1e-15)
    assert all(m.model_version == 4 for m in got.components.values())


def test_a_single_gp_is_the_any_pair_component_and_an_old_bare_gp_model_message_reads_as_one():
    from lingp_mpc_msgs.msg import GPModel as GPModelMsg

    model = _model()
    msg = itf.force_model_msg(model, 0.0)
    assert [(c["receiver_type"], c["source_type"]) for c in msg["components"]] == [("*", "*")]
    # A /gp/model of an earlier version: a bare GPModel, without the type fields set.
    bare = itf.fill_ros_message(GPModelMsg(), itf.gp_model_msg(model, 0.0))
    bare.receiver_type = bare.source_type = ""
    for m in (msg, bare):
        got = itf.force_model_from_msg(m)
        assert got.keys == [("*", "*")] and got.model_version == 3
        np.testing.assert_allclose(got.component("cf2x", "cf2x").predict(PROBE)[0], model.predict(PROBE)[0],
                                   rtol=1e-12, atol=1e-15)


def test_a_force_model_message_with_a_pair_twice_or_none_is_rejected_naming_it():
    msg = itf.force_model_msg(_swarm(), 0.0)
    msg["components"][1]["source_type"] = "cf2x"
    with pytest.raises(DataError, match=r"components\[1\]: pair \('cf2x', 'cf2x'\) appears twice"):
        itf.force_model_from_msg(msg)
    msg["components"] = []
    with pytest.raises(DataError, match="components is empty"):
        itf.force_model_from_msg(msg)
    msg = itf.force_model_msg(_swarm(), 0.0)
    msg["components"][0]["weights"] = [0.0]
    with pytest.raises(DataError, match=r"components\[0\] \('cf2x', 'cf2x'\): GPModel.weights"):
        itf.force_model_from_msg(msg)
