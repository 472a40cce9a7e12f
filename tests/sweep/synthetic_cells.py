"""Cheap cell functions for the sweep tests: they record every call and can die or be interrupted once."""

from __future__ import annotations

import os
import signal
import time
import uuid
from pathlib import Path


def _record(out_dir: Path, config: dict) -> None:
    calls = Path(out_dir) / "calls"
    calls.mkdir(exist_ok=True)
    (calls / f"{config['i']}-{os.getpid()}-{uuid.uuid4().hex}").touch()


def square_cell(config: dict, folder: Path, out_dir: Path) -> dict:
    """``i`` -> ``i**2``; with ``kill`` the first call SIGKILLs its own (worker) process, with
    ``interrupt`` the first call raises KeyboardInterrupt (a Ctrl-C in the cell). ``sleep_s``:
    sleeps that long first (a slow cell that costs no CPU); ``read``: the key of a cell whose
    artefact is added to the result as ``read_i`` (it fails when that cell has not finished);
    ``env``: the result's ``env`` holds these environment variables of the process that ran it."""
    once = Path(out_dir) / f"fault-{config['i']}"
    if (config.get("kill") or config.get("interrupt")) and not once.exists():
        once.touch()
        if config.get("kill"):
            os.kill(os.getpid(), signal.SIGKILL)
        raise KeyboardInterrupt
    time.sleep(config.get("sleep_s", 0.0))
    _record(out_dir, config)
    (folder / "artefact.txt").write_text(str(config["i"]))
    result = {"i": config["i"], "square": config["i"] ** 2, "pid": os.getpid()}
    if config.get("read"):
        result["read_i"] = int((Path(out_dir) / "cells" / config["read"] / "artefact.txt").read_text())
    if config.get("env"):
        result["env"] = {name: os.environ.get(name) for name in config["env"]}
    return result


def calls(out_dir: Path) -> list[int]:
    """The ``i`` of every completed call, sorted."""
    return sorted(int(p.name.split("-")[0]) for p in (Path(out_dir) / "calls").iterdir())
