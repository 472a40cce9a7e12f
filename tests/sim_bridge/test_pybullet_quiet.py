"""sim_bridge.pybullet_quiet: PyBullet's import banner is dropped, all other import output is kept,
and no other module imports pybullet past it."""

from __future__ import annotations

import ast
import os
import subprocess
import sys
from pathlib import Path

REPO = Path(__file__).resolve().parents[2]
QUIET_MODULE = REPO / "sim_bridge" / "pybullet_quiet.py"


def run_python(code: str, pythonpath: list[Path]) -> subprocess.CompletedProcess:
    env = dict(os.environ, PYTHONPATH=os.pathsep.join(str(p) for p in pythonpath))
    return subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, env=env, cwd=REPO, timeout=120)


def test_the_real_banner_is_printed_by_pybullet_and_dropped_by_the_quiet_import():
    bare = run_python("import pybullet", [REPO])
    assert bare.returncode == 0 and bare.stderr.startswith("pybullet build time:"), bare.stderr
    quiet = run_python("from sim_bridge.pybullet_quiet import pybullet; pybullet.connect(pybullet.DIRECT)", [REPO])
    assert quiet.returncode == 0 and quiet.stderr == "", quiet.stderr


def test_a_failing_import_still_shows_its_output_and_its_error(tmp_path):
    # A stand-in for the extension that prints the banner, a loader message and then fails.
    (tmp_path / "pybullet.py").write_text(
        "import os\n"
        "os.write(2, b'pybullet build time: Jan  1 2000 00:00:00\\n')\n"
        "os.write(2, b'libGL.so.1: cannot open shared object file\\n')\n"
        "raise ImportError('stand-in pybullet failed to load')\n"
    )
    run = run_python("import sim_bridge.pybullet_quiet", [tmp_path, REPO])
    assert run.returncode == 1
    assert run.stderr.startswith("libGL.so.1: cannot open shared object file\nTraceback"), run.stderr
    assert run.stderr.endswith("ImportError: stand-in pybullet failed to load\n"), run.stderr
    assert "build time" not in run.stderr


def _imports_pybullet(path: Path) -> bool:
    for node in ast.walk(ast.parse(path.read_text(), filename=str(path))):
        if isinstance(node, ast.Import) and any(a.name.split(".")[0] == "pybullet" for a in node.names):
            return True
        if isinstance(node, ast.ImportFrom) and node.level == 0 and (node.module or "").split(".")[0] == "pybullet":
            return True
    return False


def test_no_module_but_the_quiet_one_imports_pybullet():
    sources = [p for p in REPO.rglob("*.py") if not any(part.startswith(".") for part in p.relative_to(REPO).parts)]
    assert QUIET_MODULE in sources
    assert [str(p.relative_to(REPO)) for p in sources if _imports_pybullet(p)] == ["sim_bridge/pybullet_quiet.py"]
