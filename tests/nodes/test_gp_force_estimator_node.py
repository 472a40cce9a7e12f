"""The gp_force_estimator node's /gp/refit up to a sim time (RefitModel.until_s).

The node reads its stream in batches, niced, and may be seconds behind the sim: a refit of
"what arrived" saw 1,700-2,400 samples in the demo's collection from run to run. With
``until_s`` it waits until every stream was read past ``until_s`` (+ REFIT_MARGIN_S) and fits
the samples up to it. Independent truth: the in-process ForceEstimatorCore fed the same
synthetic stream (a hover below a neighbour; not the simulator).
"""

from __future__ import annotations

import numpy as np
from geometry_msgs.msg import PoseStamped
from lingp_mpc_msgs.msg import MotorCommand
from lingp_mpc_msgs.srv import RefitModel
from nav_msgs.msg import Odometry

from lingp_mpc_ros.control import load_mpc_params
from lingp_mpc_ros.roles.fly_params import load_fly_params
from lingp_mpc_ros.roles.force_estimator import ForceEstimatorCore
from lingp_mpc_ros.flightdata.config import load_flightdata_params
from lingp_mpc_ros.gp.config import load_gp_config
from lingp_mpc_ros.interfaces import fill_ros_message, motor_command_msg, odometry_msg, pose_msg
from lingp_mpc_ros.launcher import ros_args
from lingp_mpc_ros.nodes.common import LOCKSTEP_QOS
from lingp_mpc_ros.params import params_dir
from tests.harness import PATIENCE_S

PERIOD_S = 0.01
IDENTITY = np.array([0.0, 0.0, 0.0, 1.0])
REFIT_WAIT_S = 15.0  # refit_data_wait_s of the node under test (s of wall time)


def stream(t_s: float) -> dict[str, dict[str, np.ndarray]]:
    """Positions (m) and velocities (m/s) at ``t_s``: cf1 drifts slowly in x below cf2, which hovers."""
    return {"cf1": {"p": np.array([0.02 * t_s, 0.0, 1.0]), "v": np.array([0.02, 0.0, 0.0])},
            "cf2": {"p": np.array([0.0, 0.0, 1.3]), "v": np.zeros(3)}}


def test_refit_up_to_a_sim_time_waits_for_the_stream_and_fits_exactly_that(ros_graph):
    model = load_mpc_params().model
    core = ForceEstimatorCore(model.mass_kg, model.kf_n_per_radps2, load_fly_params().estimator.motor_tau_s,
                              load_flightdata_params(), load_gp_config())
    hover_sq = np.full(4, model.mass_kg * 9.81 / (4.0 * model.kf_n_per_radps2))
    probe = ros_graph.probe
    node = probe.node
    pubs = {(kind, d): node.create_publisher(msg_type, f"/{d}/{kind}", LOCKSTEP_QOS)
            for d in ("cf1", "cf2") for kind, msg_type in (("odom", Odometry), ("pose", PoseStamped),
                                                          ("cmd_motors", MotorCommand))}
    client = node.create_client(RefitModel, "/gp/refit")
    # The early refit below must never run out of patience on a busy machine (its data come within
    # a second or two); the late one waits the whole of it, so it is not longer than needed.
    ros_graph.start("gp_force_estimator", *ros_args([params_dir() / "nodes.yaml"], {"refit_data_wait_s": REFIT_WAIT_S}))
    probe.spin_until(lambda: client.service_is_ready() and all(p.get_subscription_count() for p in pubs.values()),
                     PATIENCE_S, "the estimator's subscriptions and /gp/refit")

    def publish(k_from: int, k_to: int) -> None:
        for k in range(k_from, k_to):
            t = k * PERIOD_S
            for d, s in stream(t).items():
                pubs[("odom", d)].publish(fill_ros_message(Odometry(), odometry_msg(t, d, s["p"], IDENTITY, s["v"], np.zeros(3))))
                pubs[("pose", d)].publish(fill_ros_message(PoseStamped(), pose_msg(t, s["p"], IDENTITY)))
                core.add_odometry(d, t, s["p"], IDENTITY, s["v"])
                core.add_pose(d, t, s["p"])
            # cf2 flies its onboard PID: no motor commands, as in the graph (the wait must not expect them).
            pubs[("cmd_motors", "cf1")].publish(fill_ros_message(MotorCommand(), motor_command_msg(t, "cf1", hover_sq)))
            core.add_command("cf1", t, hover_sq)
            probe.spin_for(0.0005)

    publish(0, 151)  # up to t = 1.5 s
    early = client.call_async(RefitModel.Request(until_s=2.0))
    probe.spin_for(1.0)
    assert not early.done(), "answered before the stream reached until_s + margin"
    publish(151, 301)  # up to t = 3.0 s
    probe.spin_until(early.done, REFIT_WAIT_S + 60.0, "the refit up to 2.0 s")
    samples = core.samples()
    expected_up_to_2 = int(np.sum(samples.t_s <= 2.0))
    assert 150 < expected_up_to_2 < len(samples)
    answer = early.result()
    assert answer.success and answer.message == "", answer
    assert answer.n_samples == expected_up_to_2

    # Beyond what will ever arrive: the wait gives up after refit_data_wait_s, fits what was read, says so.
    late = client.call_async(RefitModel.Request(until_s=50.0))
    probe.spin_until(late.done, REFIT_WAIT_S + 60.0, "the refit up to 50 s")
    answer = late.result()
    assert answer.success and answer.n_samples == len(samples), answer
    assert "read only up to" in answer.message and "/cf1/odom" in answer.message, answer.message
    assert answer.version == 2
