"""Software in the loop: the exported C step built with the host's ``cc`` and called through ctypes.

:class:`CLinMpcController` has the interface of
:class:`~lingp_mpc_ros.control.controller.LinMpcController` (``step`` -> ControlResult,
``problem``, ``params``, ``horizon``, ``reset``), so the closed loop flies it unchanged
(``lingp fly --backend c``). Float arrays of the closed loop's shapes go straight into the C
step's buffers (the reference through the Python controller's own map); NaN and inf are refused
by C and then named by the Python controller's checks, which also handle any other argument.
Everything after that (LinGP affine terms, half-spaces, ADMM, fallback, clamping) runs in C.
"""

from __future__ import annotations

import ctypes
import shutil
import tempfile
import time
from pathlib import Path

import numpy as np

from lingp_mpc_ros.cbuild import compile_shared_library
from lingp_mpc_ros.control.controller import ControlResult
from lingp_mpc_ros.control.mpc_params import MpcParams, load_mpc_params
from lingp_mpc_ros.control.problem import MpcProblem, checked_lingp, checked_step_inputs
from lingp_mpc_ros.control.reference import reference_matrix, reference_states
from lingp_mpc_ros.errors import DataError, ParameterError
from lingp_mpc_ros.model.dynamics import NU, NX
from lingp_mpc_ros.onchip.codegen import export_c
from lingp_mpc_ros.onchip.onchip_params import OnchipParams, load_onchip_params

#: Host compiler flags: the C99 the target gets, warnings as errors so that a generator change
#: that breaks portability fails here first.
HOST_CFLAGS = ("-std=c99", "-O2", "-Wall", "-Wextra", "-Werror", "-pedantic")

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
    return compile_shared_library(Path(src_dir) / "lingp_mpc.c", HOST_CFLAGS, out_path)


class _Status(ctypes.Structure):
    _fields_ = [("iterations", ctypes.c_int), ("converged", ctypes.c_int), ("fallback", ctypes.c_int),
                ("primal_residual", ctypes.c_float), ("dual_residual", ctypes.c_float)]


def _is_float_array(a) -> bool:
    return type(a) is np.ndarray and a.dtype.kind == "f"


def _ptr(a: np.ndarray):
    return a.ctypes.data_as(ctypes.POINTER(ctypes.c_float))


class CStep:
    """One loaded copy of the C step (its static state is this object's: one library file each).

    The call path is lean: the float32 input buffers (public, for a caller that fills them
    itself), the output buffers, their pointers, the status struct and the views of the C step's
    prediction arrays are made once here; a step only copies the inputs into the buffers
    (float64 -> float32) and calls C.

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
        #: Input buffers: state (12,), reference (N+1, 12), (N, 4), neighbours (K_MAX, N+1, 3) m,
        #: LinGP D (K_MAX, 3, 3) N/m and c (3,) N.
        self.x = np.zeros(NX, dtype=np.float32)
        self.x_ref = np.zeros((n + 1, NX), dtype=np.float32)
        self.u_ref = np.zeros((n, NU), dtype=np.float32)
        self.neighbours = np.zeros((k, n + 1, 3), dtype=np.float32)
        self.d_mat = np.zeros((k, 3, 3), dtype=np.float32)
        self.c_n = np.zeros(3, dtype=np.float32)
        self._u = np.zeros(NU, dtype=np.float32)
        #: The status of the last step (overwritten by the next one).
        self.status = _Status()
        self._status_ref = ctypes.byref(self.status)
        self._p = {name: _ptr(a) for name, a in (("x_ref", self.x_ref), ("u_ref", self.u_ref), ("nb", self.neighbours),
                                                 ("d_mat", self.d_mat), ("c_n", self.c_n), ("x", self.x), ("u", self._u))}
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
        self._send(*self.load(x_ref, u_ref, neighbours, d_mat, c_n))

    def load(self, x_ref: np.ndarray, u_ref: np.ndarray, neighbours: np.ndarray, d_mat: np.ndarray,
             c_n: np.ndarray) -> tuple[int, int]:
        """The inputs of :meth:`set_inputs` into the buffers only: returns (K, K') for :meth:`run`."""
        k, k_d = neighbours.shape[0], d_mat.shape[0]
        for name, count in (("neighbour_positions", k), ("lingp D", k_d)):
            if count > self.max_neighbours:
                raise DataError(f"{name}: {count} neighbours, the C step was generated for "
                                f"at most K_MAX = {self.max_neighbours} (params/onchip.yaml max_neighbours)")
        self.x_ref[...] = x_ref
        self.u_ref[...] = u_ref
        self.neighbours[:k] = neighbours
        self.d_mat[:k_d] = d_mat
        self.c_n[...] = c_n
        return k, k_d

    def _send(self, k: int, k_d: int) -> None:
        """Hand the reference, the first ``k`` neighbours and ``k_d`` LinGP terms of the buffers to C."""
        lib, p = self._lib, self._p
        self._check(lib.lingp_mpc_set_reference(p["x_ref"], p["u_ref"]), "set_reference")
        self._check(lib.lingp_mpc_set_neighbours(k, p["nb"]), "set_neighbours")
        self._check(lib.lingp_mpc_set_lingp(k_d, p["d_mat"], p["c_n"]), "set_lingp")

    def step(self, x: np.ndarray) -> tuple[np.ndarray, _Status]:
        """Rotor command (4,) ((rad/s)^2) and status (a copy) for the state x (12,)."""
        self.x[...] = x
        self._check(self._lib.lingp_mpc_step(self._p["x"], self._p["u"], self._status_ref), "step")
        return self._u.astype(float), _Status.from_buffer_copy(self.status)

    def run(self, k: int, k_d: int) -> np.ndarray:
        """:meth:`set_inputs` and :meth:`step` on what the buffers hold (the first ``k`` neighbours,
        ``k_d`` LinGP terms): the rotor command (4,) ((rad/s)^2); the status is :attr:`status`."""
        self._send(k, k_d)
        self._check(self._lib.lingp_mpc_step(self._p["x"], self._p["u"], self._status_ref), "step")
        return self._u.astype(float)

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
        self._gravity_mps2 = self.params.model.gravity_mps2

    @property
    def horizon(self) -> int:
        """Prediction horizon N (steps)."""
        return self.problem.horizon

    def reset(self) -> None:
        """Forget warm starts and the previous prediction."""
        self.c_step.reset()

    def _fill(self, x, reference, neighbour_positions, lingp) -> tuple[int, int] | None:
        """Write the step's arguments into the C step's buffers when they are float arrays of the
        shapes a closed loop passes, and return (K neighbours, K' LinGP terms); None otherwise.

        Only shapes are looked at here: NaN and inf are refused by the C setters, and then the
        checked path (:func:`step_arrays`) names the input. Anything else unusual (lists, a zero D
        without neighbours, more neighbours than K_MAX, ...) goes the checked path from the start.
        """
        c, n = self.c_step, self.problem.horizon
        if not (_is_float_array(x) and x.shape == (NX,) and _is_float_array(reference) and reference.ndim == 2
                and reference.shape[0] == n + 1 and reference.shape[1] in (6, 9, NX)):
            return None
        nb = neighbour_positions
        if nb is None:
            k = 0
        elif _is_float_array(nb) and nb.shape[-2:] == (n + 1, 3) and nb.ndim in (2, 3):
            k = 1 if nb.ndim == 2 else nb.shape[0]
        else:
            return None
        if k > c.max_neighbours:
            return None
        if lingp is None:
            k_d = 0
        elif (type(lingp) is tuple and len(lingp) == 2 and _is_float_array(lingp[0]) and _is_float_array(lingp[1])
              and lingp[1].shape == (3,) and k > 0
              and (lingp[0].shape == (k, 3, 3) or (k == 1 and lingp[0].shape == (3, 3)))):
            k_d = k
        else:
            return None
        c.x[...] = x
        full = reference.dot(reference_matrix(reference.shape[1], self._gravity_mps2))
        c.x_ref[...] = full[:, :NX]
        c.u_ref[...] = full[:n, NX:]
        if k:
            c.neighbours[:k] = nb
        if lingp is None:
            c.c_n.fill(0.0)
        else:
            c.d_mat[:k] = lingp[0]
            c.c_n[...] = lingp[1]
        return k, k_d

    def step(self, t_s: float, x, reference, neighbour_positions=None, lingp=None) -> ControlResult:
        """As :meth:`LinMpcController.step <lingp_mpc_ros.control.controller.LinMpcController.step>`.

        The usual arguments go straight into the C step's buffers (:meth:`_fill`); the others, and
        any the C step refuses, through the Python checks, which raise the error naming the input.
        """
        t0 = time.perf_counter()
        c = self.c_step
        counts = self._fill(x, reference, neighbour_positions, lingp)
        if counts is None:
            x0, x_ref, u_ref, nb, d_mat, c_n = step_arrays(self.problem, x, reference, neighbour_positions, lingp)
            counts = c.load(x_ref, u_ref, nb, d_mat, c_n)
            c.x[...] = x0
        t1 = time.perf_counter()
        try:
            u_sq = c.run(*counts)
        except DataError:
            step_arrays(self.problem, x, reference, neighbour_positions, lingp)  # raises if Python can name the input
            raise
        solve_s = time.perf_counter() - t1
        status = c.status
        x_pred, u_n = c.prediction()
        p = self.problem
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
            objective=p.trajectory_cost(c.x_ref, c.u_ref, x_pred, u_n),  # the references as C got them
            predicted_states=x_pred,
            predicted_inputs_sq=p.u_hover_sq * (1.0 + u_n),
            t_s=float(t_s),
        )
