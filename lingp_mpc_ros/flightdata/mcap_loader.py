"""The project's own MCAP logs (in-process runner or ROS graph) -> :class:`FlightData`.

Per drone ``cfN`` the bag holds ``/cfN/odom`` (nav_msgs/Odometry: world pose, body-frame
twist) and ``/cfN/cmd_motors`` (squared rotor speeds). The thrust at each odometry time is
the commanded rotor speed passed through the estimator's believed first-order lag
(:func:`commanded_rotor_sq_at`), times the controller's believed kf: no simulator truth
is read. Drones without motor commands (e.g. flown by the onboard PID) are skipped.

Beliefs come from the parameter files: mass and kf from ``params/mpc.yaml`` (``model``: a
vehicle type of params/vehicles.yaml), the lag from ``params/fly.yaml`` (``estimator.motor_tau_s``).
A drone whose id the registry lists gets its own type's mass and kf instead; so does a drone the
bag itself types: the in-process runner stores every drone's vehicle type in a ``vehicles``
Metadata record (drone -> type name), which fills in the ids the registry does not list.
"""

from __future__ import annotations

from pathlib import Path
from typing import TYPE_CHECKING, Callable, Optional

import numpy as np

from lingp_mpc_ros.errors import DataError
from lingp_mpc_ros.flightdata.config import FlightDataParams
from lingp_mpc_ros.flightdata.structure import FlightData
from lingp_mpc_ros.flightdata.thrust_models import first_order_lag
from lingp_mpc_ros.model.quad_params import quadrotor_params_for, quadrotor_params_from_mapping
from lingp_mpc_ros.params import node_params
from lingp_mpc_ros.vehicles import VehicleRegistry, load_vehicles

if TYPE_CHECKING:
    from lingp_mpc_ros.bag.reader import BagInfo


def commanded_rotor_sq_at(t_s: np.ndarray, cmd_t_s: np.ndarray, cmd_u_sq: np.ndarray,
                          motor_tau_s: float) -> tuple[np.ndarray, np.ndarray]:
    """Believed squared rotor speeds at times ``t_s`` from commands held until the next one.

    Parameters
    ----------
    t_s
        (N,) query times (s), increasing.
    cmd_t_s, cmd_u_sq
        (M,) command times (s), increasing, and (M, 4) squared rotor speeds ((rad/s)^2).
    motor_tau_s
        Time constant of the first-order lag on the rotor SPEED (s); 0 = none.

    Returns
    -------
    (omega_sq (N, 4), valid (N,))
        ``valid`` is false before the first command. The command that is in force at a query
        time t is the latest one stamped at or before t; the lag is integrated exactly over
        the piecewise-constant commands between query times.
    """
    t = np.asarray(t_s, dtype=float)
    ct = np.asarray(cmd_t_s, dtype=float)
    cu = np.asarray(cmd_u_sq, dtype=float)
    if cu.ndim != 2 or cu.shape != (ct.shape[0], 4):
        raise DataError(f"cmd_u_sq: expected shape ({ct.shape[0]}, 4), got {cu.shape}")
    index = np.searchsorted(ct, t, side="right") - 1
    valid = index >= 0
    held = np.sqrt(np.maximum(cu[np.maximum(index, 0)], 0.0))
    out = np.full((t.shape[0], 4), np.nan)
    if np.any(valid):
        tv = t[valid]
        hv = held[valid]
        # first_order_lag's out[k] uses command[k-1] over (t[k-1], t[k]]: pass the command
        # that was in force over that interval, i.e. the one held at t[k-1].
        w = np.stack([first_order_lag(hv[:, i], tv, motor_tau_s) for i in range(4)], axis=1)
        out[valid] = w * w
    return out, valid


#: A drone's believed (mass_kg, kf_n_per_radps2, vehicle type name).
Belief = tuple[float, float, str]


def _beliefs(registry: VehicleRegistry) -> tuple[Callable[[str], Belief], float]:
    """The belief of each drone id (its registry type, else params/mpc.yaml's model) and the motor lag (s)."""
    model = dict(node_params("mpc.yaml", "mpc_controller").get("model", {}) or {})
    vehicle = str(model.pop("vehicle", ""))
    where = "mpc.yaml:/mpc_controller/model"
    default = (quadrotor_params_for(registry.vehicle(vehicle), model, where=where) if vehicle
               else quadrotor_params_from_mapping(model, where))
    est = node_params("fly.yaml", "fly").get("estimator", {}) or {}

    def belief_of(drone: str) -> Belief:
        if drone not in registry.drones:
            return default.mass_kg, default.kf_n_per_radps2, vehicle
        typed = registry.type_of(drone)
        return typed.mass_kg, typed.kf_n_per_radps2, typed.name

    return belief_of, float(est.get("motor_tau_s", 0.0))


def flights_from_mcap(path, belief_of: Callable[[str], Belief], motor_tau_s: float,
                      info: Optional[BagInfo] = None) -> list[FlightData]:
    """One :class:`FlightData` per drone that has both odometry and motor commands.

    ``belief_of(drone)`` gives the drone's believed mass (kg), kf (N/(rad/s)^2) and type name;
    ``info`` is the bag's :func:`~lingp_mpc_ros.bag.reader.bag_info` if the caller has it.
    """
    from lingp_mpc_ros.bag.reader import bag_info, decode_messages, read_messages
    from lingp_mpc_ros.interfaces.command_msgs import motor_command_from_msg
    from lingp_mpc_ros.interfaces.state_msgs import odometry_from_msg

    odom: dict[str, list] = {}
    cmds: dict[str, list] = {}
    info = info or bag_info(path)
    # Per-drone topics /cfN/<kind>: odometry and motor commands.
    wanted = [t for t in info.topics if len(t.strip("/").split("/")) == 2 and t.endswith(("/odom", "/cmd_motors"))]
    for bag_msg, msg in decode_messages(read_messages(path, topics=wanted)):
        drone, kind = bag_msg.topic.strip("/").split("/")
        if kind == "odom":
            odom.setdefault(drone, []).append(odometry_from_msg(msg))
        elif kind == "cmd_motors":
            cmds.setdefault(drone, []).append(motor_command_from_msg(msg))
    flights = []
    for drone in sorted(odom):
        if drone not in cmds:
            continue
        rows = [r for r in odom[drone] if np.all(np.isfinite(np.concatenate(r[1:])))]
        t = np.array([r[0] for r in rows])
        keep = np.concatenate([[True], np.diff(t) > 0]) if t.size else np.zeros(0, bool)
        rows = [r for r, k in zip(rows, keep) if k]
        t = t[keep]
        ct = np.array([c[0] for c in cmds[drone]])
        cu = np.vstack([c[1] for c in cmds[drone]])
        order = np.argsort(ct, kind="stable")
        omega_sq, valid = commanded_rotor_sq_at(t, ct[order], cu[order], motor_tau_s)
        if valid.sum() < 2:
            continue
        sel = np.flatnonzero(valid)
        mass_kg, kf_n_per_radps2, vehicle_type = belief_of(drone)
        flights.append(FlightData.from_rotor_speeds(
            drone, t[sel], np.vstack([rows[i][1] for i in sel]), np.vstack([rows[i][2] for i in sel]),
            np.vstack([rows[i][3] for i in sel]), omega_sq[sel], kf_n_per_radps2, mass_kg, source="mcap",
            vehicle_type=vehicle_type))
    if not flights:
        raise DataError(f"{path}: no drone with both /cfN/odom and /cfN/cmd_motors; topics needed for force samples")
    return flights


def load_mcap(path: Path, params: Optional[FlightDataParams] = None,
              registry: Optional[VehicleRegistry] = None) -> list[FlightData]:
    """:func:`lingp_mpc_ros.flightdata.load_flight` reader for ``.mcap`` (beliefs from params/ and
    the bag's ``vehicles`` metadata)."""
    from lingp_mpc_ros.bag.reader import bag_info

    info = bag_info(path)  # one pass for the topics and the vehicle types
    registry = registry or load_vehicles()
    typed_by_bag = info.metadata.get("vehicles", {})
    registry = registry.with_drones({d: t for d, t in typed_by_bag.items() if d not in registry.drones})
    return flights_from_mcap(path, *_beliefs(registry), info=info)


def _register() -> None:
    from lingp_mpc_ros.flightdata.importers import register_loader

    register_loader(".mcap", load_mcap)


_register()
