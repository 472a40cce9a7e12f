"""Importers: real CSV schemas -> :class:`FlightData`, and the file-type dispatch.

Mass and thrust model of a logged drone are its vehicle type's in ``params/vehicles.yaml``:
by the drone id in the file name (Neural-Swarm: ``..._cf101.csv``), or the source's
``default_type`` where the logs name no drone (NanoBench, IMRCLab). Three CSV schemas are
recognised from their header (not from the folder name):

- Neural-Swarm (``t_s, x_m, ..., pwm1..pwm4, vbat_V``): thrust from the type's PWM + battery
  polynomial; its logged ``ax..az_mps2`` (onboard, mocap-fused, world frame, gravity
  reaction included) is kept as the trusted acceleration: it reproduces the published
  downwash medians and correlates at 0.98 with the differentiated velocity.
- NanoBench (``t, px, ..., motor_motor_m1.., pwr_pm_vbat``): Vicon pose/velocity, thrust
  from the type's CF2.1 polynomial with a per-flight hover gain (see :class:`FlightDataParams`). Its IMU acceleration is body-frame and vibration-laden,
  so no acceleration is kept and the velocity is differentiated instead.
- IMRCLab (``t_ms, ..., rpm1..rpm4, vbat_mV``): per-rotor thrust kf * omega^2 (the type's
  kf) from the measured RPM; acceleration by differentiation for the same reason.

Other file types plug in with :func:`register_loader` (the MCAP reader registers ``.mcap``).
An id missing from the registry raises :class:`~lingp_mpc_ros.vehicles.UnknownVehicleError`.
"""

from __future__ import annotations

import re
from pathlib import Path
from typing import Callable, Dict, Optional

import numpy as np

from lingp_mpc_ros.errors import DataError
from lingp_mpc_ros.flightdata.config import FlightDataParams
from lingp_mpc_ros.flightdata.structure import FlightData
from lingp_mpc_ros.flightdata.thrust_models import PwmBatteryPolynomial, first_order_lag, rpm_to_rad_s
from lingp_mpc_ros.rotation import quaternion_to_matrix
from lingp_mpc_ros.vehicles import VehicleRegistry, VehicleType, load_vehicles

Loader = Callable[[Path, FlightDataParams, VehicleRegistry], "list[FlightData]"]
_LOADERS: Dict[str, Loader] = {}

_SCHEMAS = {
    "neural_swarm": ("t_s", "x_m", "vx_mps", "ax_mps2", "qw", "pwm1", "pwm4", "vbat_V"),
    "nanobench": ("t", "px", "vx", "qw", "motor_motor_m1", "motor_motor_m4", "pwr_pm_vbat"),
    "imrclab": ("t_ms", "x_m", "vx_mps", "qw", "rpm1", "rpm4", "vbat_mV"),
}


def _read_csv(path: Path) -> dict[str, np.ndarray]:
    try:
        with path.open("r", encoding="utf-8") as stream:
            header = [h.strip() for h in stream.readline().strip().split(",")]
            body = np.loadtxt(stream, delimiter=",", ndmin=2)
    except FileNotFoundError:
        raise DataError(f"flight log {path} does not exist") from None
    except ValueError as exc:
        raise DataError(f"flight log {path}: not a numeric CSV: {exc}") from None
    if body.shape[1] != len(header):
        raise DataError(f"flight log {path}: {len(header)} header columns but {body.shape[1]} data columns")
    return {name: body[:, i] for i, name in enumerate(header)}


def detect_csv_schema(header: "list[str] | set[str]") -> str:
    """Name the schema of a CSV header: ``neural_swarm``, ``nanobench`` or ``imrclab``."""
    names = set(header)
    for schema, required in _SCHEMAS.items():
        if set(required) <= names:
            return schema
    raise DataError(f"unknown CSV flight-log schema; header starts {sorted(names)[:8]}...; expected the "
                    f"columns of one of {sorted(_SCHEMAS)}: {_SCHEMAS}")


def _stack(cols: dict[str, np.ndarray], names: tuple[str, ...]) -> np.ndarray:
    return np.stack([cols[n] for n in names], axis=1)


def drone_id(path: Path) -> str:
    """The drone id in a log's file name (``..._cf101.csv`` -> ``"cf101"``), else the file stem."""
    match = re.search(r"cf\d+", Path(path).stem, flags=re.IGNORECASE)
    return match.group(0).lower() if match else Path(path).stem


def polynomial_of(vehicle: VehicleType, params: FlightDataParams, path: Path) -> PwmBatteryPolynomial:
    """The PWM + battery thrust polynomial of ``vehicle`` (DataError if its type has none)."""
    if vehicle.thrust_poly_g is None:
        raise DataError(f"{path}: the log gives PWM, but vehicle type {vehicle.name!r} has no thrust_poly_g "
                        "in the vehicle registry; expected the 5 coefficients of its motor model")
    return PwmBatteryPolynomial(*vehicle.thrust_poly_g, vbat_ref_v=params.neural_swarm_vbat_ref_v)


def _keep_increasing(cols: dict[str, np.ndarray], tkey: str) -> dict[str, np.ndarray]:
    # Logs occasionally repeat a timestamp; keep the first row of each so t is strictly increasing.
    t = cols[tkey]
    keep = np.concatenate([[True], np.diff(t) > 0])
    if not np.all(np.diff(t[keep]) > 0):
        raise DataError(f"time column {tkey!r} goes backwards")
    return {k: v[keep] for k, v in cols.items()}


def load_neural_swarm(path, params: Optional[FlightDataParams] = None,
                      registry: Optional[VehicleRegistry] = None) -> FlightData:
    """Read one Neural-Swarm CSV (one drone; its type from the id in the file name).

    Thrust: the type's PWM + battery polynomial (+ optional lag); mass: the type's.
    """
    params = params or FlightDataParams()
    path = Path(path)
    name = drone_id(path)
    vehicle = (registry or load_vehicles()).type_of(name)
    cols = _keep_increasing(_read_csv(path), "t_s")
    t_s = cols["t_s"]
    rotor = polynomial_of(vehicle, params, path).rotor_thrust_n(_stack(cols, ("pwm1", "pwm2", "pwm3", "pwm4")),
                                                                cols["vbat_V"])
    if params.neural_swarm_motor_lag_s > 0:
        rotor = np.stack([first_order_lag(rotor[:, i], t_s, params.neural_swarm_motor_lag_s) for i in range(4)], 1)
    return FlightData(
        name=name, t_s=t_s, position_m=_stack(cols, ("x_m", "y_m", "z_m")),
        quaternion_xyzw=_stack(cols, ("qx", "qy", "qz", "qw")),
        velocity_mps=_stack(cols, ("vx_mps", "vy_mps", "vz_mps")), mass_kg=vehicle.mass_kg,
        thrust_n=rotor.sum(axis=1), rotor_thrust_n=rotor,
        acceleration_mps2=_stack(cols, ("ax_mps2", "ay_mps2", "az_mps2")), vbat_v=cols["vbat_V"],
        source="neural_swarm", vehicle_type=vehicle.name)


def load_nanobench(path, params: Optional[FlightDataParams] = None,
                   registry: Optional[VehicleRegistry] = None) -> FlightData:
    """Read one NanoBench CSV: Vicon pose and velocity, PWM + battery thrust polynomial.

    The logs name no drone: mass and polynomial are the registry's ``default_type.nanobench``.
    """
    params = params or FlightDataParams()
    path = Path(path)
    vehicle = (registry or load_vehicles()).default_type_of("nanobench")
    cols = _keep_increasing(_read_csv(path), "t")
    rotor = polynomial_of(vehicle, params, path).rotor_thrust_n(
        _stack(cols, ("motor_motor_m1", "motor_motor_m2", "motor_motor_m3", "motor_motor_m4")), cols["pwr_pm_vbat"])
    if params.nanobench_hover_calibrate:
        # Why: no published thrust model for this firmware's motor ratios (see FlightDataParams).
        airborne = (cols["pz"] > 0.2) & (rotor.sum(axis=1) > 0)
        if airborne.sum() < 10:
            raise DataError(f"{path}: nanobench_hover_calibrate needs airborne rows (pz > 0.2 m), found {int(airborne.sum())}")
        rotor = rotor * (vehicle.mass_kg * 9.81 / np.median(rotor.sum(axis=1)[airborne]))
    return FlightData(
        name=path.stem, t_s=cols["t"], position_m=_stack(cols, ("px", "py", "pz")),
        quaternion_xyzw=_stack(cols, ("qx", "qy", "qz", "qw")), velocity_mps=_stack(cols, ("vx", "vy", "vz")),
        mass_kg=vehicle.mass_kg, thrust_n=rotor.sum(axis=1), rotor_thrust_n=rotor,
        vbat_v=cols["pwr_pm_vbat"], source="nanobench", vehicle_type=vehicle.name)


def load_imrclab(path, params: Optional[FlightDataParams] = None,
                 registry: Optional[VehicleRegistry] = None) -> FlightData:
    """Read one IMRCLab flight CSV (onboard estimate, 500 Hz): thrust kf * omega^2 from measured RPM.

    The logs name no drone: mass and kf are the registry's ``default_type.imrclab``.
    """
    params = params or FlightDataParams()
    path = Path(path)
    vehicle = (registry or load_vehicles()).default_type_of("imrclab")
    cols = _keep_increasing(_read_csv(path), "t_ms")
    rpm = _stack(cols, ("rpm1", "rpm2", "rpm3", "rpm4"))
    rotor = vehicle.kf_n_per_radps2 * rpm_to_rad_s(rpm) ** 2
    return FlightData(
        name=path.stem, t_s=cols["t_ms"] * 1e-3, position_m=_stack(cols, ("x_m", "y_m", "z_m")),
        quaternion_xyzw=_stack(cols, ("qx", "qy", "qz", "qw")),
        velocity_mps=_stack(cols, ("vx_mps", "vy_mps", "vz_mps")), mass_kg=vehicle.mass_kg,
        thrust_n=rotor.sum(axis=1), rotor_thrust_n=rotor, rpm=rpm, vbat_v=cols["vbat_mV"] * 1e-3,
        source="imrclab", vehicle_type=vehicle.name)


_CSV_READERS = {"neural_swarm": load_neural_swarm, "nanobench": load_nanobench, "imrclab": load_imrclab}


def _load_csv(path: Path, params: FlightDataParams, registry: VehicleRegistry) -> "list[FlightData]":
    with path.open("r", encoding="utf-8") as stream:
        header = [h.strip() for h in stream.readline().strip().split(",")]
    return [_CSV_READERS[detect_csv_schema(header)](path, params, registry)]


def register_loader(suffix: str, loader: Loader) -> None:
    """Register a reader for files ending in ``suffix`` (e.g. ``".mcap"``).

    ``loader(path, params, registry)`` returns a list of :class:`FlightData` (one per drone in
    the file); ``registry`` is the :class:`~lingp_mpc_ros.vehicles.VehicleRegistry` to type them.
    """
    _LOADERS[suffix.lower()] = loader


register_loader(".csv", _load_csv)


def load_flight(path, params: Optional[FlightDataParams] = None,
                registry: Optional[VehicleRegistry] = None) -> "list[FlightData]":
    """Load every drone in one file, dispatching on the file type (suffix).

    ``registry`` types the drones (default: ``params/vehicles.yaml``).

    Returns
    -------
    list of FlightData
        One entry per drone (a real CSV holds one drone; an MCAP bag may hold several).
    """
    params = params or FlightDataParams()
    path = Path(path)
    loader = _LOADERS.get(path.suffix.lower())
    if loader is None:
        raise DataError(f"{path}: no flight-log reader for file type {path.suffix!r}; known: {sorted(_LOADERS)}")
    if not path.exists():
        raise DataError(f"flight log {path} does not exist")
    return list(loader(path, params, registry or load_vehicles()))


def imu_specific_force_world(flight_quaternion_xyzw: np.ndarray, acc_body_g: np.ndarray) -> np.ndarray:
    """Rotate a body-frame accelerometer reading (in g) to world-frame m/s^2 (gravity reaction included).

    Provided for comparison only: the importers do not use it (see the module docstring).
    """
    from lingp_mpc_ros.flightdata.thrust_models import STANDARD_GRAVITY_MPS2
    rot = quaternion_to_matrix(flight_quaternion_xyzw)
    return np.einsum("nij,nj->ni", rot, np.asarray(acc_body_g, dtype=float)) * STANDARD_GRAVITY_MPS2
