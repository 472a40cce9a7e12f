"""Build a C source into a shared library with the host's ``cc``, once, into a cache keyed by its hash.

Generic (no knowledge of what the source computes), so that the simulator core may use it
(tests/sim_bridge/test_dependencies.py): :func:`cached_shared_library` compiles ``source`` the
first time and returns the cached file afterwards. The file name carries a hash of the source,
the flags, the compiler's path and the machine, so an edited source or another compiler gets
its own file and a stale one is never loaded.

Several processes may build at once (pytest-xdist workers): each compiles into its own
temporary file in the cache directory and renames it over the final name, an atomic
operation, so a reader sees either no file or a complete one.

The cache directory is ``$LINGP_CACHE_DIR``, else ``$XDG_CACHE_HOME/lingp_mpc_ros``, else
``~/.cache/lingp_mpc_ros``.
"""

from __future__ import annotations

import hashlib
import os
import platform
import shutil
import subprocess
import tempfile
from pathlib import Path
from typing import Sequence

from lingp_mpc_ros.errors import LingpError


class BuildError(LingpError):
    """No C compiler, or the compiler rejected the source; the message says which and why."""


def cache_dir() -> Path:
    """Directory of the cached libraries (created on first build)."""
    explicit = os.environ.get("LINGP_CACHE_DIR")
    if explicit:
        return Path(explicit)
    xdg = os.environ.get("XDG_CACHE_HOME")
    return (Path(xdg) if xdg else Path.home() / ".cache") / "lingp_mpc_ros"


def find_compiler() -> str | None:
    """Path of the host's ``cc``, or None if there is none."""
    return shutil.which("cc")


def _require_compiler() -> str:
    cc = find_compiler()
    if cc is None:
        raise BuildError("no C compiler: `cc` is not on PATH (install gcc)")
    return cc


def compile_shared_library(source: Path, flags: Sequence[str], out_path: Path) -> Path:
    """Compile ``source`` with ``cc <flags> -fPIC -shared -o out_path ... -lm``, uncached.

    Raises
    ------
    BuildError
        No ``cc`` on PATH, or the compilation failed (the compiler's messages are in the error).
    """
    cc = _require_compiler()
    cmd = [cc, *flags, "-fPIC", "-shared", "-o", str(out_path), str(source), "-lm"]
    proc = subprocess.run(cmd, capture_output=True, text=True)
    if proc.returncode != 0:
        raise BuildError(f"building {source} failed ({' '.join(cmd)}):\n{proc.stderr.strip()}")
    return Path(out_path)


def cached_shared_library(source: Path, flags: Sequence[str], name: str | None = None) -> Path:
    """Path of ``source`` compiled with ``cc <flags> -fPIC -shared ... -lm``, built now if not cached.

    Parameters
    ----------
    source
        One C file.
    flags
        Compiler flags (part of the cache key).
    name
        Stem of the library's file name (default: the source's stem).

    Raises
    ------
    BuildError
        No ``cc`` on PATH, or the compilation failed (the compiler's messages are in the error).
    """
    cc = _require_compiler()
    source = Path(source)
    text = source.read_bytes()
    key = hashlib.sha256(b"\0".join([text, " ".join(flags).encode(), os.path.realpath(cc).encode(),
                                     platform.machine().encode()])).hexdigest()[:16]
    directory = cache_dir()
    out = directory / f"lib{name or source.stem}-{key}.so"
    if out.is_file():
        return out
    directory.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(prefix=f".{out.stem}-", suffix=".so", dir=directory)
    os.close(fd)
    try:
        compile_shared_library(source, flags, Path(tmp))
        os.replace(tmp, out)
    finally:
        if os.path.exists(tmp):
            os.unlink(tmp)
    return out
