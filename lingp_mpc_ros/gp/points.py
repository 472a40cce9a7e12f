"""Query points for ``lingp gp predict``: one neighbour (dx,dy,dz) or several typed ones per row.

Two layouts of a CSV with a header:

- ``dx,dy,dz`` (m, p_neighbour - p_self): one neighbour of unspecified type (``"*"``).
- ``self,neighbour_1,dx_1,dy_1,dz_1,neighbour_2,dx_2,...``: drone ids, their types from the
  vehicle registry; an empty or NaN neighbour (id and offsets) means no such neighbour.
"""

from __future__ import annotations

import csv
import dataclasses
import math
import re
from typing import Callable

import numpy as np

from lingp_mpc_ros.errors import DataError

_SLOT = re.compile(r"^(neighbour|dx|dy|dz)_(\d+)$")
_AXES = ("dx", "dy", "dz")


@dataclasses.dataclass(frozen=True)
class QueryRows:
    """Rows to predict: (N,) receiver types, (N, K) neighbour types ("" = none), (N, K, 3) offsets in m, mask."""

    receiver_type: np.ndarray
    neighbour_type: np.ndarray
    d_m: np.ndarray
    mask: np.ndarray


def _missing(text: str) -> bool:
    return text.strip() == "" or text.strip().lower() == "nan"


def _number(text: str, where: str) -> float:
    try:
        return float(text)
    except ValueError:
        raise DataError(f"{where}: {text!r} is not a number (expected an offset in m, or empty)") from None


def read_points(path: str, type_of: Callable[[str], str] | None = None) -> QueryRows:
    """Parse a points CSV (module docstring). ``type_of`` maps a drone id to its type name.

    Raises
    ------
    DataError
        Unreadable file, missing or inconsistent columns (``dx_2`` without ``dy_2``, a
        neighbour id without ``self``, ...), or a row whose neighbour id and offsets disagree.
    """
    try:
        with open(path, "r", encoding="utf-8", newline="") as stream:
            table = [row for row in csv.reader(stream) if any(c.strip() for c in row)]
    except (OSError, UnicodeDecodeError) as exc:
        raise DataError(f"--points {path}: cannot read a CSV ({exc})") from None
    if not table:
        raise DataError(f"--points {path}: empty file; expected a header with dx,dy,dz or self,neighbour_1,dx_1,...")
    header = [h.strip() for h in table[0]]
    body = table[1:]
    col = {h: i for i, h in enumerate(header)}
    slots = sorted({int(m.group(2)) for m in map(_SLOT.match, header) if m})
    if slots and any(a in col for a in _AXES):
        raise DataError(f"--points {path}: both dx,dy,dz and numbered columns ({header}); use one layout")
    if not slots:
        missing = [c for c in _AXES if c not in col]
        if missing:
            raise DataError(f"--points {path}: missing column(s) {missing}; expected dx,dy,dz in m, or "
                            "self,neighbour_1,dx_1,dy_1,dz_1,...")
        d = np.array([[_number(r[col[a]], f"--points {path} line {n + 2} column {a}") for a in _AXES]
                      for n, r in enumerate(body)]).reshape(-1, 1, 3)
        if not np.all(np.isfinite(d)):
            raise DataError(f"--points {path}: NaN/empty offsets in the dx,dy,dz layout (line "
                            f"{int(np.flatnonzero(~np.all(np.isfinite(d), axis=(1, 2)))[0]) + 2})")
        n = d.shape[0]
        return QueryRows(np.full(n, "*", dtype=object), np.full((n, 1), "*", dtype=object), d, np.ones((n, 1), bool))
    for k in slots:
        absent = [f"{c}_{k}" for c in ("neighbour",) + _AXES if f"{c}_{k}" not in col]
        if absent:
            raise DataError(f"--points {path}: neighbour {k} has column(s) {sorted(set(header) & {f'{c}_{k}' for c in ('neighbour',) + _AXES})} "
                            f"but not {absent}; every neighbour k needs neighbour_k, dx_k, dy_k, dz_k")
    if "self" not in col:
        raise DataError(f"--points {path}: neighbour columns without a 'self' column (the receiving drone's id)")
    if type_of is None:
        raise DataError(f"--points {path}: drone ids need the vehicle registry to give their types")
    n, kmax = len(body), len(slots)
    recv = np.empty(n, dtype=object)
    src = np.full((n, kmax), "", dtype=object)
    d = np.full((n, kmax, 3), np.nan)
    for r, row in enumerate(body):
        where = f"--points {path} line {r + 2}"
        if len(row) != len(header):
            raise DataError(f"{where}: {len(row)} fields, header has {len(header)}")
        if _missing(row[col["self"]]):
            raise DataError(f"{where}: column self is empty; expected the receiving drone's id")
        recv[r] = type_of(row[col["self"]].strip())
        for s, k in enumerate(slots):
            name = row[col[f"neighbour_{k}"]]
            vals = [row[col[f"{a}_{k}"]] for a in _AXES]
            given = [not _missing(v) for v in vals]
            if _missing(name) and not any(given):
                continue
            if _missing(name) or not all(given):
                shown = {f"neighbour_{k}": name, **{f"{a}_{k}": v for a, v in zip(_AXES, vals)}}
                raise DataError(f"{where}: neighbour {k} is incomplete {shown}; give its id and dx, dy, dz, "
                                "or leave all four empty")
            d[r, s] = [_number(v, f"{where} column {a}_{k}") for a, v in zip(_AXES, vals)]
            if not all(map(math.isfinite, d[r, s])):
                raise DataError(f"{where}: neighbour {k} offsets {d[r, s].tolist()} are not finite")
            src[r, s] = type_of(name.strip())
    return QueryRows(recv, src, d, src != "")
