"""Cheap cell functions for the sweep tests: they record every call and can die or be interrupted once."""

from __future__ import annotations

import os
import signal
import uuid
from pathlib import Path


def _record(out_dir: Path, config: dict) -> None:
    calls = Path(out_dir) / "calls"
    calls.mkdir(exist_ok=True)
    (calls / f"{config['i']}-{os.getpid()}-{uuid.uuid4().hex}").touch()


def square_cell(config: dict, folder: Path, out_dir: Path) -> dict:
    """``i`` -> ``i**2``; with ``kill`` the first call SIGKILLs its own (worker) process, with
    ``interrupt`` the first call raises KeyboardInterrupt (a Ctrl-C in the cell)."""
    once = Path(out_dir) / f"fault-{config['i']}"
    if (config.get("kill") or config.get("interrupt")) and not once.exists():
        once.touch()
        if config.get("kill"):
            os.kill(os.getpid(), signal.SIGKILL)
        raise KeyboardInterrupt
    _record(out_dir, config)
    (folder / "artefact.txt").write_text(str(config["i"]))
    return {"i": config["i"], "square": config["i"] ** 2, "pid": os.getpid()}


def calls(out_dir: Path) -> list[int]:
    """The ``i`` of every completed call, sorted."""
    return sorted(int(p.name.split("-")[0]) for p in (Path(out_dir) / "calls").iterdir())
