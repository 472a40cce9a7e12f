"""PyBullet without its import banner: the one place that imports ``pybullet``.

The C extension writes ``pybullet build time: <date> <time>`` to file descriptor 2 when it is
imported, so every command that touched the simulator started with that line on stderr.
It is a C ``fprintf``: replacing ``sys.stderr`` does not catch it, only the descriptor
itself can be redirected. Everything else written to descriptor 2 during the import
(an error of the dynamic loader, a Python warning) is written back, so only the banner goes.

Usage::

    from sim_bridge.pybullet_quiet import pybullet as pb
"""

from __future__ import annotations

import os
import sys
import tempfile
from types import ModuleType

BANNER_PREFIX = b"pybullet build time:"
"""Start of the line the extension prints at import; the only output dropped."""


def without_banner(text: bytes) -> bytes:
    """``text`` with every line that starts with :data:`BANNER_PREFIX` removed."""
    return b"".join(line for line in text.splitlines(keepends=True) if not line.startswith(BANNER_PREFIX))


def _flush_stderr() -> None:
    # Python's own stderr buffer goes to the descriptor that is current when it is flushed.
    if sys.stderr is not None:
        sys.stderr.flush()


def _import_pybullet() -> ModuleType:
    try:
        saved_fd = os.dup(2)
    except OSError:
        # No descriptor 2 (a daemon with stderr closed): nothing to print the banner to.
        import pybullet

        return pybullet
    _flush_stderr()
    with tempfile.TemporaryFile() as caught:
        os.dup2(caught.fileno(), 2)
        try:
            import pybullet
        finally:
            _flush_stderr()
            os.dup2(saved_fd, 2)
            os.close(saved_fd)
            caught.seek(0)
            rest = memoryview(without_banner(caught.read()))
            while rest:
                rest = rest[os.write(2, rest):]
    return pybullet


pybullet = _import_pybullet()
