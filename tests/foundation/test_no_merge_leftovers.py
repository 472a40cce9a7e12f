"""No file of the repository keeps a merge's conflict markers (one reached README.md once: Markdown is
read by no linter)."""

from __future__ import annotations

import re
import subprocess

from tests.conftest import REPO_ROOT

MARKER = re.compile(r"^(<{7} |>{7} |={7}$)")


def test_no_tracked_text_file_has_conflict_markers():
    files = subprocess.run(["git", "ls-files"], cwd=REPO_ROOT, capture_output=True, text=True, check=True).stdout.split()
    assert len(files) > 100  # the listing worked
    found = []
    for name in files:
        path = REPO_ROOT / name
        try:
            lines = path.read_text(encoding="utf-8").splitlines()
        except (UnicodeDecodeError, FileNotFoundError, IsADirectoryError):
            continue  # binary (e.g. the recorded on-chip inputs)
        found += [f"{name}:{i + 1}" for i, line in enumerate(lines) if MARKER.match(line)]
    assert found == []
