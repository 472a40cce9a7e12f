"""The compiled effects kernel (``sim_bridge/c/swarm_kernel.c``): loading, the switch, the call path.

:class:`sim_bridge.swarm_sim.SwarmSim` computes the per-physics-step effects (motor lag,
thrust and yaw torque per rotor, ground effect, rotor and frame drag, wind, downwash over all
pairs, the rotation to the world frame) and, per control period, the true body rates and the
onboard estimate either in numpy (the reference) or with this kernel. The two agree to
rounding (tests/sim_bridge/test_kernel.py); the kernel exists because at a few drones the
numpy path's cost is per-call overhead, not arithmetic.

Which path runs: ``physics_kernel`` in params/sim.yaml, ``auto`` (the kernel if the host has
a ``cc``, else numpy), ``c`` (the kernel, an error without a compiler) or ``numpy``; with
``auto`` the environment variable ``LINGP_SIM_KERNEL`` (``c`` or ``numpy``) decides, so that
a whole command (``lingp fly``, ``lingp gap diagnose``) can run on either path. Random numbers
stay numpy's: the kernel reads the samples numpy drew, in place.

The library is built once per source hash into the cache of :mod:`lingp_mpc_ros.cbuild` and
loaded once per process.
"""

from __future__ import annotations

import ctypes
import functools
import logging
import os
import weakref
from pathlib import Path

import numpy as np

from lingp_mpc_ros.cbuild import BuildError, cached_shared_library, find_compiler

from sim_bridge.config import PHYSICS_KERNELS
from sim_bridge.errors import SimConfigError

SOURCE = Path(__file__).with_name("c") / "swarm_kernel.c"
#: C99 as written; no FMA contraction, so that the kernel rounds like numpy on every architecture.
CFLAGS = ("-std=c99", "-O2", "-Wall", "-Wextra", "-ffp-contract=off")
ENV_SWITCH = "LINGP_SIM_KERNEL"
STATE_COLS = 13
"""Columns of the kernel's state buffer: position (3), quaternion (4), velocity (3), angular velocity (3, world)."""
DOWNWASH_CODES = {None: 0, "realistic": 1, "paper": 2}

_log = logging.getLogger(__name__)


class _Context(ctypes.Structure):
    """Mirror of ``simk_context`` in swarm_kernel.c (field order and types must match)."""

    _fields_ = [(name, ctypes.c_int) for name in
                ("n", "n_sub", "ground_effect", "drag", "downwash", "downwash_by_pair")] + [
        ("ge_h_min_m", ctypes.c_double), ("frame_drag_n_per_mps", ctypes.c_double),
        ("wind_mps", ctypes.c_double * 3), ("dw", ctypes.c_double * 6)] + [
        (name, ctypes.c_void_p) for name in
        ("thrust_geometry", "yaw_row", "ge_coeff", "rotor_pos_t", "drag_coeff", "lag_decay", "gain_ij",
         "prop_radius_m", "kf", "u_cmd", "w0", "mix", "ge_upright", "w_sub", "state", "force_torque", "fz_sum",
         "table")]


@functools.cache
def _library() -> ctypes.CDLL:
    lib = ctypes.CDLL(str(cached_shared_library(SOURCE, CFLAGS)))
    lib.simk_begin_period.restype = None
    lib.simk_forces.restype = None
    lib.simk_end_period.restype = ctypes.c_int
    lib.simk_mocap.restype = None
    lib.simk_mocap.argtypes = [ctypes.c_void_p, ctypes.c_void_p, ctypes.c_void_p, ctypes.c_double, ctypes.c_double,
                               ctypes.c_void_p]
    return lib


def kernel_library(choice: str) -> ctypes.CDLL | None:
    """The loaded kernel for the ``physics_kernel`` value ``choice`` (validated by the config), or None for numpy.

    ``auto`` without a compiler (or when the build fails) falls back to numpy and says so in
    one log line per process; ``c`` raises instead.
    """
    if choice == "auto":
        env = os.environ.get(ENV_SWITCH, "auto")
        if env not in PHYSICS_KERNELS:
            raise SimConfigError(f"environment: {ENV_SWITCH} = {env!r}; expected one of {list(PHYSICS_KERNELS)}")
        choice = env
    if choice == "numpy":
        return None
    if choice == "auto" and find_compiler() is None:
        _note_fallback("no C compiler (`cc`) on PATH")
        return None
    try:
        return _library()
    except (BuildError, OSError) as exc:
        if choice == "c":
            raise SimConfigError(f"sim config: physics_kernel = 'c' but the kernel is unavailable: {exc}") from exc
        _note_fallback(str(exc).splitlines()[0])
        return None


@functools.cache
def _note_fallback(reason: str) -> None:
    _log.warning("sim_bridge: %s; the simulator runs its numpy effects path (slower, same results)", reason)


def _pointer(array: np.ndarray) -> int:
    return array.ctypes.data


class EffectsKernel:
    """One simulator's kernel context: parameter arrays, period buffers and outputs, all owned here.

    Parameters
    ----------
    lib
        The loaded library (:func:`kernel_library`).
    n, n_sub
        Drones; physics steps per control period.
    thrust_geometry
        (n, 4, 4) [F_z, tau_x, tau_y, tau_z] per newton of each rotor's thrust.
    yaw_row
        (n, 4) yaw torque (N m) per (rad/s)^2 of each rotor.
    ge_coeff
        (n,) ground-effect C (r_prop / 4)^2 (m^2); ``ge_h_min_m`` the height floor (m), None: off.
    rotor_pos_t
        (n, 3, 4) rotor positions (m, body), one column per rotor.
    drag_coeff
        (3,) -c_xy, -c_xy, -c_z (zeros with rotor drag off); ``drag_on``: rotor or frame drag acts.
    lag_decay
        (n_sub, n) exp(-k dt / tau) for k = 1..n_sub.
    """

    def __init__(self, lib: ctypes.CDLL, n: int, n_sub: int, thrust_geometry: np.ndarray, yaw_row: np.ndarray,
                 ge_coeff: np.ndarray, ge_h_min_m: float | None, rotor_pos_t: np.ndarray, drag_coeff: np.ndarray,
                 drag_on: bool, lag_decay: np.ndarray) -> None:
        self._lib = lib
        f8 = np.float64
        self._arrays = {
            "thrust_geometry": np.ascontiguousarray(thrust_geometry, f8), "yaw_row": np.ascontiguousarray(yaw_row, f8),
            "ge_coeff": np.ascontiguousarray(ge_coeff, f8).reshape(n), "rotor_pos_t": np.ascontiguousarray(rotor_pos_t, f8),
            "drag_coeff": np.ascontiguousarray(drag_coeff, f8).reshape(3),
            "lag_decay": np.ascontiguousarray(lag_decay, f8).reshape(n_sub, n),
            "gain_ij": np.zeros((n, n)), "prop_radius_m": np.zeros(n), "kf": np.zeros(n), "u_cmd": np.zeros((n, 4)),
            "w0": np.zeros((n, 4)), "mix": np.zeros((n, 4, 4)), "ge_upright": np.zeros(n),
            "w_sub": np.zeros((n_sub, n, 4)), "force_torque": np.zeros((n, 6)), "fz_sum": np.zeros(n),
            "table": np.zeros(n * 33), "mocap": np.zeros(n * 8)}
        #: The state PyBullet reports, written by the simulator after every physics step
        #: (``state[:] = flat list``: a ctypes array takes a list faster than numpy does).
        self.state = (ctypes.c_double * (n * STATE_COLS))()
        self.state_np = np.frombuffer(self.state, dtype=f8).reshape(n, STATE_COLS)
        ctx = _Context(n=n, n_sub=n_sub, ground_effect=int(ge_h_min_m is not None), drag=int(drag_on),
                       ge_h_min_m=0.0 if ge_h_min_m is None else float(ge_h_min_m))
        for name, array in self._arrays.items():
            setattr(ctx, name, _pointer(array))
        ctx.state = ctypes.addressof(self.state)
        self._ctx = ctx
        self._ref = ctypes.byref(ctx)
        a = self._arrays
        self._kf, self._w0, self._u_cmd = a["kf"], a["w0"], a["u_cmd"]
        # One block per field (swarm_kernel.c simk_end_period): a copy of a block, iterated, gives
        # every field's array, fewer numpy calls than slicing one row-per-drone table.
        self._vec3 = a["table"][:21 * n].reshape(7, n, 3)
        self._vec4 = a["table"][21 * n:].reshape(3, n, 4)
        # The force/torque output as a ctypes array: slicing it gives the lists PyBullet takes.
        self._ft = (ctypes.c_double * (n * 6)).from_buffer(a["force_torque"])
        self.force_torque_np = a["force_torque"]
        self._mocap_p = a["mocap"][:3 * n].reshape(n, 3)
        self._mocap_q = a["mocap"][3 * n:7 * n].reshape(n, 4)
        self._mocap_kept = (ctypes.c_double * n).from_buffer(a["mocap"], 7 * n * 8)
        self._mocap_ptr = _pointer(a["mocap"])
        # Noise source -> its current block and the block's addresses (weak: a reset makes new sources).
        self._rows: weakref.WeakKeyDictionary = weakref.WeakKeyDictionary()

    def set_world(self, downwash, wind_mps: np.ndarray, frame_drag_n_per_mps: float) -> None:
        """Per reset: the downwash model (:class:`sim_bridge.downwash.DownwashModel` or None) and the wind."""
        ctx = self._ctx
        ctx.wind_mps[:] = [float(v) for v in wind_mps]
        ctx.frame_drag_n_per_mps = float(frame_drag_n_per_mps)
        if downwash is None:
            ctx.downwash = 0
            return
        p = downwash.params
        ctx.downwash = DOWNWASH_CODES[p.preset]
        ctx.downwash_by_pair = int(downwash.by_pair)
        if p.preset == "paper":
            q = p.paper
            ctx.dw[:] = [q.coeff_1, q.coeff_2_per_m, q.coeff_3_m, q.beta_min_m, q.dz_min_m, q.max_lateral_m]
            self._arrays["prop_radius_m"][:] = downwash.prop_radius_m
        else:
            q = p.realistic
            ctx.dw[:] = [q.amplitude_n, q.rise_m, q.decay_m, q.width_0_m, q.width_slope, 0.0]
            self._arrays["gain_ij"][:] = downwash.gain_ij

    def set_rotor_speeds(self, w_radps: np.ndarray) -> None:
        """Rotor speeds now (n, 4) (rad/s), at reset; afterwards the kernel carries them from period to period."""
        self._w0[...] = w_radps

    def begin_period(self, u_cmd: np.ndarray, kf: np.ndarray) -> None:
        """Commanded squared rotor speeds (n, 4) ((rad/s)^2) and this period's kf (n,): mixer, motor lag
        of every step, ground-effect gate."""
        self._u_cmd[...] = u_cmd
        self._kf[...] = kf
        self._lib.simk_begin_period(self._ref)

    def forces(self, k: int) -> list:
        """Physics step ``k`` of the period: the flat list [F (3, N), tau (3, N m)] per drone, world frame."""
        self._lib.simk_forces(self._ref, k)
        return self._ft[:]

    def end_period(self, noise=None, std=None) -> tuple[np.ndarray, np.ndarray] | None:
        """Fresh arrays (7, n, 3) [truth p, v, omega_body, estimate p, v, omega_body, interaction force] and
        (3, n, 4) [truth q, estimate q, rotor speeds], or None if the state is not finite. ``noise``: the
        :class:`sim_bridge.noise.NormalBlocks` of the estimate (None: no estimate noise); ``std``: (3,)
        position, velocity and rate standard deviations."""
        if noise is None:
            code = self._lib.simk_end_period(self._ref, None, None, None)
        else:
            code = self._lib.simk_end_period(self._ref, *self._next_sample(noise), std)
        return None if code else (self._vec3.copy(), self._vec4.copy())

    def mocap(self, noise, position_std_m: float, drop_threshold: float) -> tuple[np.ndarray, np.ndarray, list]:
        """A mocap measurement of the current state with the next sample of ``noise`` (the
        :class:`sim_bridge.noise.NormalBlocks` of the mocap): fresh positions (n, 3), quaternions
        (n, 4) and per drone whether the sample is kept (1.0) or dropped (0.0)."""
        z, rot = self._next_sample(noise)
        self._lib.simk_mocap(self._ref, z, rot, position_std_m, drop_threshold, self._mocap_ptr)
        return self._mocap_p.copy(), self._mocap_q.copy(), self._mocap_kept[:]

    def _next_sample(self, noise) -> tuple[ctypes.c_void_p, ctypes.c_void_p | None]:
        """Addresses of the next sample of ``noise`` and of its quaternions dq (None without)."""
        k = noise.next_row()
        block = noise.draws
        cached = self._rows.get(noise)
        if cached is None or cached[0] is not block:
            # A new block (every 256 samples): its base addresses, once (array.ctypes is slow per call).
            dq = noise.quaternions
            cached = (block, block.ctypes.data, block.strides[0], None if dq is None else dq.ctypes.data,
                      None if dq is None else dq.strides[0])
            self._rows[noise] = cached
        _, base, stride, dq_base, dq_stride = cached
        return ctypes.c_void_p(base + k * stride), (None if dq_base is None else ctypes.c_void_p(dq_base + k * dq_stride))
