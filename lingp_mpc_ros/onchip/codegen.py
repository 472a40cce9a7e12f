"""`lingp export c`: the LinMPC-LinGP step as C99 (float32, static memory, libm only).

The algorithm is the fixed source ``c/lingp_mpc.c`` (the cached-Riccati ADMM of
:mod:`lingp_mpc_ros.control.admm_backend`); what depends on the parameters is generated from the
very :class:`~lingp_mpc_ros.control.problem.MpcProblem` the Python controller builds (same
loaders, same discretization and Riccati solution), so no constant is copied by hand:

- ``lingp_mpc_config.h``: horizon, K_MAX, limits, penalties, tolerances as macros;
- ``lingp_mpc_model.inc``: the constant matrix-vector products (A, B, B^T, K, K^T, P, C1, C2,
  Q_N, G, the fallback LQR gain) unrolled, exact zeros left out, and the diagonal weights.
"""

from __future__ import annotations

import dataclasses
import shutil
import tempfile
from importlib import resources
from pathlib import Path

import numpy as np

from lingp_mpc_ros.control.mpc_params import MpcParams
from lingp_mpc_ros.control.problem import POS_IDX, TILT_IDX, MpcProblem
from lingp_mpc_ros.errors import ParameterError
from lingp_mpc_ros.model.dynamics import NU, NX
from lingp_mpc_ros.onchip.onchip_params import OnchipParams

#: The files of the exported directory; the first two are copied, the others generated.
SOURCES = ("lingp_mpc.h", "lingp_mpc.c")
GENERATED = ("lingp_mpc_config.h", "lingp_mpc_model.inc")


@dataclasses.dataclass(frozen=True)
class ExportedCode:
    """What :func:`export_c` wrote.

    Attributes
    ----------
    out_dir
        The directory with the C sources.
    horizon
        N of the generated step.
    max_neighbours
        K_MAX.
    static_ram_bytes
        Static data of the step (.bss) counted from its arrays (bytes); the target build
        measures the real figure.
    """

    out_dir: Path
    horizon: int
    max_neighbours: int
    static_ram_bytes: int


def static_ram_bytes(horizon: int, max_neighbours: int) -> int:
    """Bytes of the static arrays of ``lingp_mpc.c`` for horizon N and K_MAX neighbours (float32)."""
    n, k = horizon, max_neighbours
    floats = (
        3 * (n + 1) * NX  # x_ref, q_ref, predicted states
        + 4 * n * NU  # r_ref, u_ref, predicted inputs, feedforward
        + k * (n + 1) * 3 + 9 * k + 3  # neighbours, LinGP
        + 2 * n * NX  # w, P w
        + n * k * 4  # half-space normals and offsets
        + 5 * n * (NU + 2 + 3)  # slack, dual, out, new slack, slack - dual
        + 3 * n  # predicted positions
    )
    return 4 * floats + n * k + 8 * 4  # + half-space flags and the int counters


def _c_float(value: float) -> str:
    """A float32 literal that reads back as the nearest float32 of ``value`` (9 significant digits
    round-trip float32), parenthesized when negative so that it is safe in a macro."""
    text = f"{float(np.float32(value)):.9g}"
    if not any(ch in text for ch in ".e"):
        text += ".0"
    return f"({text}f)" if text.startswith("-") else f"{text}f"


def c_matvec(name: str, matrix: np.ndarray) -> str:
    """C function ``name(x, y)`` computing y = M x, unrolled, zero entries left out."""
    m = np.asarray(matrix, dtype=float)
    lines = [f"static void {name}(const float *x, float *y)", "{"]
    for i in range(m.shape[0]):
        terms = [f"{_c_float(v)} * x[{j}]" for j, v in enumerate(m[i]) if np.float32(v) != 0.0]
        lines.append(f"    y[{i}] = {' + '.join(terms) if terms else '0.0f'};")
    lines.append("}")
    return "\n".join(lines) + "\n"


def _c_array(name: str, values: np.ndarray) -> str:
    return f"static const float {name}[{values.size}] = {{{', '.join(_c_float(v) for v in values.ravel())}}};\n"


def config_header(problem: MpcProblem, max_neighbours: int) -> str:
    """``lingp_mpc_config.h``: the sizes and scalar settings of the step as macros."""
    p = problem.params
    admm, cons, quad = p.admm, p.constraints, p.model
    if list(TILT_IDX) != [3, 4] or list(POS_IDX) != [0, 1, 2]:
        raise ParameterError(f"the C step expects roll/pitch at [3, 4] and positions at [0, 1, 2], got "
                             f"{list(TILT_IDX)}, {list(POS_IDX)}")
    macros = {
        "LINGP_N": str(problem.horizon),
        "LINGP_NX": str(NX),
        "LINGP_NU": str(NU),
        "LINGP_K_MAX": str(max_neighbours),
        "LINGP_CONTROL_PERIOD_S": _c_float(p.control_period_s),
        "LINGP_U_HOVER_SQ": _c_float(problem.u_hover_sq),
        "LINGP_GRAVITY_MPS2": _c_float(quad.gravity_mps2),
        "LINGP_U_LO": _c_float(problem.u_lo),
        "LINGP_U_HI": _c_float(problem.u_hi),
        "LINGP_TILT_MAX": _c_float(problem.tilt_max_rad),
        "LINGP_MIN_SEP_M": _c_float(cons.min_separation_m),
        "LINGP_ACTIVATION_M": _c_float(cons.collision_activation_m),
        "LINGP_RHO_U": _c_float(admm.rho),
        "LINGP_RHO_TILT": _c_float(admm.rho_tilt),
        "LINGP_RHO_POS": _c_float(admm.rho_position),
        "LINGP_ALPHA": _c_float(admm.alpha),
        "LINGP_MAX_ITER": str(admm.max_iter),
        "LINGP_EPS_PRIMAL": _c_float(admm.eps_primal),
        "LINGP_EPS_DUAL": _c_float(admm.eps_dual),
        "LINGP_CHECK_EVERY": str(admm.check_every),
        "LINGP_ACCEPT_INACCURATE": str(int(p.fallback.accept_inaccurate)),
    }
    body = "".join(f"#define {k} {v}\n" for k, v in macros.items())
    return ("/* Generated by `lingp export c` from params/ (mpc.yaml, vehicles.yaml, timing.yaml, onchip.yaml):"
            " do not edit. */\n#ifndef LINGP_MPC_CONFIG_H\n#define LINGP_MPC_CONFIG_H\n\n" + body + "\n#endif\n")


def model_source(problem: MpcProblem) -> str:
    """``lingp_mpc_model.inc``: the constant matrix-vector products and weights."""
    lqr = problem.admm_lqr
    parts = [
        "/* Generated by `lingp export c` from the Python MpcProblem: do not edit. */\n",
        c_matvec("mv_a", problem.a),
        c_matvec("mv_b", problem.b),
        c_matvec("mv_bt", problem.b.T),
        c_matvec("mv_k", lqr.k),
        c_matvec("mv_kt", lqr.k.T),
        c_matvec("mv_p", lqr.p),
        c_matvec("mv_c1", lqr.c1),
        c_matvec("mv_c2", lqr.c2),
        c_matvec("mv_qn", problem.q_terminal),
        c_matvec("mv_g", problem.g),
        c_matvec("mv_k_lqr", problem.lqr.k),
        _c_array("lingp_q_diag", problem.q_diag),
        _c_array("lingp_r_diag", problem.r_diag),
    ]
    return "\n".join(parts)


def export_c(out_dir: str | Path, params: MpcParams, onchip: OnchipParams, horizon: int | None = None) -> ExportedCode:
    """Write the C step for ``params`` (horizon overridden by ``horizon``) into ``out_dir``.

    Everything is written to a temporary directory first and moved into place at the end, so a
    rejected configuration leaves nothing half-done.

    Raises
    ------
    ParameterError
        The horizon's static data and the reserved stack exceed ``onchip.ram_budget_bytes``, or
        ``out_dir`` exists and is not empty.
    """
    n = int(params.horizon if horizon is None else horizon)
    if n < 1:
        raise ParameterError(f"horizon = {n}: expected an integer >= 1")
    ram = static_ram_bytes(n, onchip.max_neighbours)
    if ram + onchip.stack_bytes > onchip.ram_budget_bytes:
        raise ParameterError(
            f"horizon = {n}: the step needs {ram} B of static data + {onchip.stack_bytes} B of stack, more than "
            f"ram_budget_bytes = {onchip.ram_budget_bytes} (params/onchip.yaml); choose a shorter horizon")
    out = Path(out_dir)
    if out.exists() and (not out.is_dir() or any(out.iterdir())):
        raise ParameterError(f"--out {out}: exists and is not an empty directory; give a new one")
    problem = MpcProblem(params, n)
    out.parent.mkdir(parents=True, exist_ok=True)
    tmp = Path(tempfile.mkdtemp(prefix=f".{out.name}.", dir=out.parent))
    try:
        src = resources.files("lingp_mpc_ros.onchip") / "c"
        for name in SOURCES:
            (tmp / name).write_text((src / name).read_text())
        (tmp / GENERATED[0]).write_text(config_header(problem, onchip.max_neighbours))
        (tmp / GENERATED[1]).write_text(model_source(problem))
        if out.exists():
            out.rmdir()
        tmp.rename(out)
    except BaseException:
        shutil.rmtree(tmp, ignore_errors=True)
        raise
    return ExportedCode(out_dir=out, horizon=n, max_neighbours=onchip.max_neighbours, static_ram_bytes=ram)
