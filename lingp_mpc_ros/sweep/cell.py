"""A sweep cell: a JSON-able config, a stable key, and its result cached on disk.

A cell names its function as ``"package.module:function"`` (importable in any worker process)
with the signature ``fn(config: dict, folder: Path, out_dir: Path) -> dict``: a pure function
of ``config`` (which carries the seed) that writes its artefacts into ``folder``
(``<out_dir>/cells/<key>/``) and returns a JSON-able result. The key hashes the function name,
the config and the keys of the cells it reads (``needs``), so a changed config (its own or an
upstream cell's) is a new cell and an unchanged one is found again.
"""

from __future__ import annotations

import dataclasses
import hashlib
import importlib
import json
import os
import time
from pathlib import Path
from typing import Optional, Sequence

from lingp_mpc_ros.errors import ParameterError

RESULT_FILE = "result.json"
#: Beside the result: what the cell cost where it ran (never read back into a result).
TIMING_FILE = "timing.json"


def _canonical(obj) -> str:
    return json.dumps(obj, sort_keys=True, separators=(",", ":"), allow_nan=False)


@dataclasses.dataclass(frozen=True)
class Cell:
    """One cell of a sweep.

    Attributes
    ----------
    fn
        ``"package.module:function"``, the cell function.
    config
        JSON-able parameters of the cell, seed included.
    name
        Readable prefix of the key (progress lines, folder names).
    needs
        Keys of the cells whose artefacts this one reads: it starts once they have finished.
    """

    fn: str
    config: dict
    name: str = "cell"
    needs: tuple = ()

    def __post_init__(self) -> None:
        if ":" not in self.fn:
            raise ParameterError(f"cell fn = {self.fn!r}: expected 'package.module:function'")
        try:
            _canonical(self.config)
        except (TypeError, ValueError) as exc:
            raise ParameterError(f"cell {self.name!r} config: not JSON-able ({exc}); expected plain "
                                 "dicts, lists, strings, finite numbers") from exc
        needs = self.needs
        if isinstance(needs, str) or not isinstance(needs, (tuple, list)) or not all(isinstance(k, str) for k in needs):
            raise ParameterError(f"cell {self.name!r} needs = {self.needs!r}: expected a tuple of cell keys (strings)")
        object.__setattr__(self, "needs", tuple(needs))

    @property
    def key(self) -> str:
        """``<name>-<first 12 hex digits of sha256(fn, config[, needs])>``: stable across processes and runs."""
        ident = {"fn": self.fn, "config": self.config, **({"needs": list(self.needs)} if self.needs else {})}
        digest = hashlib.sha256(_canonical(ident).encode()).hexdigest()
        return f"{self.name}-{digest[:12]}"


def cell_folder(out_dir: Path, key: str) -> Path:
    """``<out_dir>/cells/<key>/``: a cell's artefacts and its ``result.json``."""
    return Path(out_dir) / "cells" / key


def cached_result(out_dir: Path, key: str) -> Optional[dict]:
    """The finished cell's result, or None when it has not finished (no ``result.json``)."""
    path = cell_folder(out_dir, key) / RESULT_FILE
    if not path.is_file():
        return None
    return json.loads(path.read_text(encoding="utf-8"))


def _write_atomically(path: Path, text: str) -> None:
    # Written last and renamed into place: a cell killed mid-write leaves no result, so it reruns.
    tmp = path.with_name(f".{path.name}.{os.getpid()}.tmp")
    tmp.write_text(text, encoding="utf-8")
    os.replace(tmp, path)


def execute_cell(fn: str, config: dict, key: str, out_dir: str) -> dict:
    """Run one cell unless its result is on disk; write ``result.json`` last; return the result.

    Runs in the worker process: the cell function is imported there, so every worker makes its
    own simulator connection. ``timing.json`` beside it records the cell's wall time, its own
    CPU time (this thread's) and its process's CPU time over the cell (Dask's threads included),
    in s, and the worker's pid.
    """
    done = cached_result(Path(out_dir), key)
    if done is not None:
        return done
    start = (time.time(), time.perf_counter(), time.thread_time(), time.process_time())
    module, _, name = fn.partition(":")
    func = getattr(importlib.import_module(module), name)
    folder = cell_folder(Path(out_dir), key)
    folder.mkdir(parents=True, exist_ok=True)
    result = func(config, folder, Path(out_dir))
    timing = {"start_unix_s": start[0], "wall_s": time.perf_counter() - start[1],
              "cpu_s": time.thread_time() - start[2], "process_cpu_s": time.process_time() - start[3],
              "pid": os.getpid()}
    _write_atomically(folder / TIMING_FILE, json.dumps(timing, indent=1, sort_keys=True))
    _write_atomically(folder / RESULT_FILE, json.dumps(result, indent=1, sort_keys=True))
    return result


def params_fingerprint(files: Sequence[str]) -> dict[str, str]:
    """sha256 (16 hex digits) of each named parameter file in :func:`~lingp_mpc_ros.params.params_dir`.

    A cell whose function loads parameter files itself carries this in its config (naming the
    files its kind reads), so editing one of them makes new cells instead of reusing stale
    results, and editing any other file keeps them.
    """
    from lingp_mpc_ros.params import params_dir

    out = {}
    for name in sorted(set(files)):
        path = params_dir() / name
        if not path.is_file():
            raise ParameterError(f"params_fingerprint: parameter file {path} does not exist; expected a file "
                                 "of params/ (a cell kind's declared reads)")
        out[name] = hashlib.sha256(path.read_bytes()).hexdigest()[:16]
    return out
