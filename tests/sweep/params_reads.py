"""Which files of params/ a piece of code opens: an audit hook (PEP 578) on ``open``."""

from __future__ import annotations

import contextlib
import os
import sys
from pathlib import Path

_records: list[set] = []
_installed = False


def _hook(event: str, args: tuple) -> None:
    if not _records or event != "open" or not isinstance(args[0], (str, os.PathLike)):
        return
    path = Path(args[0]).resolve()
    for record in _records:
        if path.parent == record.folder:
            record.add(path.name)


class _Record(set):
    def __init__(self, folder: Path) -> None:
        super().__init__()
        self.folder = folder


@contextlib.contextmanager
def params_files_read():
    """Yield the set of names of the params/ files opened inside the ``with`` block."""
    global _installed
    from lingp_mpc_ros.params import params_dir

    if not _installed:  # an audit hook cannot be removed: one for the whole test process, idle outside
        sys.addaudithook(_hook)
        _installed = True
    record = _Record(params_dir().resolve())
    _records.append(record)
    try:
        yield record
    finally:
        _records.remove(record)
