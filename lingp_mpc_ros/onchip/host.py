"""Software in the loop: the exported C step built with the host's ``cc`` and called through ctypes.

:class:`CLinMpcController` has the interface of
:class:`~lingp_mpc_ros.control.controller.LinMpcController` (``step`` -> ControlResult,
``problem``, ``params``, ``horizon``, ``reset``), so the closed loop flies it unchanged
(``lingp fly --backend c``). The inputs are checked and turned into the C step's arrays by the
same helpers the Python controller uses; everything after that (LinGP affine terms, half-spaces,
ADMM, fallback, clamping) runs in C.
"""

from __future__ import annotations

import ctypes
import shutil
import subprocess
import tempfile
import time
from pathlib import Path

import numpy as np

from lingp_mpc_ros.control.controller import ControlResult
from lingp_mpc_ros.control.mpc_params import MpcParams, load_mpc_params
from lingp_mpc_ros.control.problem import MpcProblem, StepData, checked_lingp, checked_step_inputs
from lingp_mpc_ros.control.reference import reference_states
from lingp_mpc_ros.errors import DataError, ParameterError
from lingp_mpc_ros.model.dynamics import NU, NX
from lingp_mpc_ros.onchip.codegen import export_c
from lingp_mpc_ros.onchip.onchip_params import OnchipParams, load_onchip_params

#: Host compiler flags: the C99 the target gets, warnings as errors so that a generator change
#: that breaks portability fails here first.
HOST_CFLAGS = ("-std=c99", "-O2", "-Wall", "-Wextra", "-Werror", "-pedantic", "-fPIC", "-shared")

_ERRORS = {-1: "an input is not finite", -2: "more neighbours or LinGP terms than K_MAX",
           -3: "LinGP D terms given but not one per neighbour"}


def require_tool(name: str, package: str) -> str:
    """Path of the executable ``name``, or a :class:`ParameterError` saying how to install it."""
    path = shutil.which(name)
    if path is None:
        raise ParameterError(f"{name} not found: install the Debian package {package} "
                             f"(tools/install_toolchain.sh does, as root)")
    return path


def build_host_library(src_dir: Path, out_path: Path) -> Path:
    """Compile the exported sources in ``src_dir`` into the shared library ``out_path``."""
    cc = require_tool("cc", "gcc")
    cmd = [cc, *HOST_CFLAGS, "-o", str(out_path), str(Path(src_dir) / "lingp_mpc.c"), "-lm"]
    proc = subprocess.run(cmd, capture_output=True, text=True)
    if proc.returncode != 0:
        raise ParameterError(f"host build failed ({' '.join(cmd)}):\n{proc.stderr.strip()}")
    return out_path


class _Status(ctypes.Structure):
    _fields_ = [("iterations", ctypes.c_int), ("converged", ctypes.c_int), ("fallback", ctypes.c_int),
                ("primal_residual", ctypes.c_float), ("dual_residual", ctypes.c_float)]


def _ptr(a: np.ndarray):
    return a.ctypes.data_as(ctypes.POINTER(ctypes.c_float))


class CStep:
    """One loaded copy of the C step (its static state is this object's: one library file each).

    The call path is lean: float32 input and output buffers, their pointers, the status struct
    and the views of the C step's prediction arrays are made once here; a step only copies
    the inputs into the buffers (float64 -> float32) and calls C.

    Parameters
    ----------
    library
        Path of the shared library built by :func:`build_host_library`.
    horizon, max_neighbours
        N and K_MAX it was generated for.
    """

    def __init__(self, library: Path, horizon: int, max_neighbours: int) -> None:
        self.horizon = horizon
        self.max_neighbours = max_neighbours
        lib = ctypes.CDLL(str(library))
        fp = ctypes.POINTER(ctypes.c_float)
        lib.lingp_mpc_init.restype = None
        for name, args in (("lingp_mpc_set_reference", [fp, fp]), ("lingp_mpc_set_lingp", [ctypes.c_int, fp, fp]),
                           ("lingp_mpc_set_neighbours", [ctypes.c_int, fp]),
                           ("lingp_mpc_step", [fp, fp, ctypes.POINTER(_Status)])):
            getattr(lib, name).argtypes = args
            getattr(lib, name).restype = ctypes.c_int
        for name in ("lingp_mpc_predicted_states", "lingp_mpc_predicted_inputs"):
            getattr(lib, name).restype = fp
        self._lib = lib
        lib.lingp_mpc_init()
        n, k = horizon, max_neighbours
        self._x_ref = np.zeros((n + 1, NX), dtype=np.float32)
        self._u_ref = np.zeros((n, NU), dtype=np.float32)
        self._nb = np.zeros((k, n + 1, 3), dtype=np.float32)
        self._d_mat = np.zeros((k, 3, 3), dtype=np.float32)
        self._c_n = np.zeros(3, dtype=np.float32)
        self._x = np.zeros(NX, dtype=np.float32)
        self._u = np.zeros(NU, dtype=np.float32)
        self._status = _Status()
        self._status_ref = ctypes.byref(self._status)
        self._p = {name: _ptr(getattr(self, "_" + name)) for name in ("x_ref", "u_ref", "nb", "d_mat", "c_n", "x", "u")}
        # The prediction arrays are static in the C step: their addresses never change.
        self._x_pred = np.ctypeslib.as_array(lib.lingp_mpc_predicted_states(), shape=((n + 1) * NX,)).reshape(n + 1, NX)
        self._u_pred = np.ctypeslib.as_array(lib.lingp_mpc_predicted_inputs(), shape=(n * NU,)).reshape(n, NU)

    def _check(self, code: int, call: str) -> None:
        if code != 0:
            raise DataError(f"{call}: {_ERRORS.get(code, f'error {code}')}")

    def reset(self) -> None:
        """Forget warm start, prediction, reference, neighbours and LinGP."""
        self._lib.lingp_mpc_init()

    def set_inputs(self, x_ref: np.ndarray, u_ref: np.ndarray, neighbours: np.ndarray, d_mat: np.ndarray,
                   c_n: np.ndarray) -> None:
        """Reference (N+1, 12), (N, 4); neighbours (K, N+1, 3) m; LinGP D (K' , 3, 3) N/m (K' = 0 or K), c (3,) N."""
        k, k_d = neighbours.shape[0], d_mat.shape[0]
        for name, count in (("neighbour_positions", k), ("lingp D", k_d)):
            if count > self.max_neighbours:
                raise DataError(f"{name}: {count} neighbours, the C step was generated for "
                                f"at most K_MAX = {self.max_neighbours} (params/onchip.yaml max_neighbours)")
        p = self._p
        self._x_ref[...] = x_ref
        self._u_ref[...] = u_ref
        self._nb[:k] = neighbours
        self._d_mat[:k_d] = d_mat
        self._c_n[...] = c_n
        self._check(self._lib.lingp_mpc_set_reference(p["x_ref"], p["u_ref"]), "set_reference")
        self._check(self._lib.lingp_mpc_set_neighbours(k, p["nb"]), "set_neighbours")
        self._check(self._lib.lingp_mpc_set_lingp(k_d, p["d_mat"], p["c_n"]), "set_lingp")

    def step(self, x: np.ndarray) -> tuple[np.ndarray, _Status]:
        """Rotor command (4,) ((rad/s)^2) and status (a copy) for the state x (12,)."""
        self._x[...] = x
        self._check(self._lib.lingp_mpc_step(self._p["x"], self._p["u"], self._status_ref), "step")
        return self._u.astype(float), _Status.from_buffer_copy(self._status)

    def prediction(self) -> tuple[np.ndarray, np.ndarray]:
        """Last step's predicted states (N+1, 12) and normalized inputs (N, 4) (copies)."""
        return self._x_pred.astype(float), self._u_pred.astype(float)


def step_arrays(problem: MpcProblem, x, reference, neighbour_positions, lingp):
    """The C step's inputs from the Python step's arguments, checked by the Python helpers:
    (x0 (12,), x_ref (N+1, 12), u_ref (N, 4), neighbours (K, N+1, 3), D (K' , 3, 3), c (3,))."""
    n = problem.horizon
    x0, nb = checked_step_inputs(x, neighbour_positions, n)
    x_ref, u_ref = reference_states(reference, n, problem.params.model.gravity_mps2)
    nb = np.zeros((0, n + 1, 3)) if nb is None else nb
    checked = checked_lingp(lingp, nb.shape[0])  # without neighbours it gives D as (0, 3, 3)
    d_mat, c_n = (np.zeros((0, 3, 3)), np.zeros(3)) if checked is None else checked
    return x0, x_ref, u_ref, nb, d_mat, c_n


class CLinMpcController:
    """LinMPC(-LinGP) whose step runs in the exported C (host build), for the closed loop.

    Parameters
    ----------
    params
        MPC parameters; default: params/mpc.yaml.
    horizon
        Overrides ``params.horizon``.
    onchip
        Export parameters; default: params/onchip.yaml.
    """

    backend_name = "c"

    def __init__(self, params: MpcParams | None = None, horizon: int | None = None,
                 onchip: OnchipParams | None = None) -> None:
        self.params = load_mpc_params() if params is None else params
        self.problem = MpcProblem(self.params, horizon)
        onchip = load_onchip_params() if onchip is None else onchip
        self._dir = Path(tempfile.mkdtemp(prefix="lingp_c_"))
        try:
            exported = export_c(self._dir / "src", self.params, onchip, self.problem.horizon)
            lib = build_host_library(exported.out_dir, self._dir / "liblingp_mpc.so")
            self.c_step = CStep(lib, self.problem.horizon, onchip.max_neighbours)
        finally:
            # The loaded library stays mapped; the files are no longer needed.
            shutil.rmtree(self._dir, ignore_errors=True)
        n = self.problem.horizon
        # The objective reads only the references of its StepData: the other fields, made once.
        self._no_terms = {"w": np.zeros((n, NX)), "normals": np.zeros((n, 0, 3)), "offsets_m": np.zeros((n, 0))}

    @property
    def horizon(self) -> int:
        """Prediction horizon N (steps)."""
        return self.problem.horizon

    def reset(self) -> None:
        """Forget warm starts and the previous prediction."""
        self.c_step.reset()

    def step(self, t_s: float, x, reference, neighbour_positions=None, lingp=None) -> ControlResult:
        """As :meth:`LinMpcController.step <lingp_mpc_ros.control.controller.LinMpcController.step>`."""
        t0 = time.perf_counter()
        x0, x_ref, u_ref, nb, d_mat, c_n = step_arrays(self.problem, x, reference, neighbour_positions, lingp)
        self.c_step.set_inputs(x_ref, u_ref, nb, d_mat, c_n)
        t1 = time.perf_counter()
        u_sq, status = self.c_step.step(x0)
        solve_s = time.perf_counter() - t1
        x_pred, u_n = self.c_step.prediction()
        p = self.problem
        data = StepData(x0=x0, x_ref=x_ref, u_ref=u_ref, **self._no_terms)
        return ControlResult(
            u_sq=u_sq,
            success=bool(status.converged),
            status="solved" if status.converged else "max_iter_reached",
            iterations=int(status.iterations),
            solve_time_s=solve_s,
            step_time_s=time.perf_counter() - t0,
            fallback_used=bool(status.fallback),
            backend=self.backend_name,
            primal_residual=float(status.primal_residual),
            dual_residual=float(status.dual_residual),
            objective=p.objective(data, x_pred, u_n),
            predicted_states=x_pred,
            predicted_inputs_sq=p.u_hover_sq * (1.0 + u_n),
            t_s=float(t_s),
        )
