"""Progress output: one line per step when not a tty, a bar redrawn in place on a tty."""

from __future__ import annotations

import io
import os
import pty
import re
import subprocess
import sys

from lingp_mpc_ros.progress import Progress
from tests.conftest import REPO_ROOT


class _Tty(io.StringIO):
    def isatty(self) -> bool:
        return True


def test_plain_lines_when_not_a_tty():
    out = io.StringIO()
    p = Progress(4, "lingp table", stream=out)
    p.advance("cell a")
    p.advance("cell b")
    lines = out.getvalue().splitlines()
    assert len(lines) == 2 and "\r" not in out.getvalue()
    assert re.fullmatch(r"lingp table \[2/4\] cell b \(elapsed \d+:\d\d, left ~\d+:\d\d\)", lines[1]), lines[1]


def test_a_bar_on_a_tty_ends_with_a_newline_when_done():
    out = _Tty()
    p = Progress(4, "sweep", stream=out, width=8)
    p.advance("a")
    assert out.getvalue().startswith("\r\033[Ksweep [##------] 1/4 elapsed ") and "\n" not in out.getvalue()
    p.advance("b", steps=5)  # more than the total: clamped
    last = out.getvalue().split("\r\033[K")[-1]
    assert last.startswith("sweep [########] 4/4 ") and last.endswith("b\n")


def test_many_small_steps_give_a_plain_line_per_period_and_the_last_one():
    out = io.StringIO()
    p = Progress(100, "lingp collect", stream=out, plain_period_s=3600.0)  # longer than this loop takes
    for t in range(1, 101):
        p.advance(f"t = {t} s")
    p.note("a note is always shown")
    lines = out.getvalue().splitlines()
    assert [line.split(" (")[0] for line in lines] == ["lingp collect [1/100] t = 1 s", "lingp collect [100/100] t = 100 s",
                                                       "lingp collect [100/100] a note is always shown"]


SCRIPT = "from lingp_mpc_ros.progress import Progress\np = Progress(3, 'job')\nfor i in range(3):\n    p.advance(f'step {i}')\n"


def _run_with_stderr(stderr) -> subprocess.Popen:
    env = {**os.environ, "PYTHONPATH": str(REPO_ROOT)}
    return subprocess.Popen([sys.executable, "-c", SCRIPT], stderr=stderr, env=env, cwd=REPO_ROOT)


def test_a_process_whose_stderr_is_a_terminal_draws_the_bar_and_a_pipe_gets_lines():
    # The same default stream (sys.stderr) decides by itself: a pseudo-terminal, as a user's shell gives.
    controller, terminal = pty.openpty()
    process = _run_with_stderr(terminal)
    os.close(terminal)
    drawn = b""
    while True:
        try:
            chunk = os.read(controller, 4096)
        except OSError:  # EIO: the child closed the terminal
            break
        if not chunk:
            break
        drawn += chunk
    os.close(controller)
    assert process.wait() == 0
    frames = drawn.decode().split("\r\033[K")[1:]
    assert [f.split(" elapsed")[0] for f in frames] == [f"job [{bar}] {k}/3" for k, bar in
                                                         ((1, "#" * 8 + "-" * 16), (2, "#" * 16 + "-" * 8), (3, "#" * 24))]
    assert frames[-1].endswith("step 2\r\n")  # the terminal's line discipline turns \n into \r\n

    piped = _run_with_stderr(subprocess.PIPE)
    _, err = piped.communicate()
    lines = err.decode().splitlines()
    assert [line.split(" (")[0] for line in lines] == ["job [1/3] step 0", "job [2/3] step 1", "job [3/3] step 2"]


def test_lingp_demo_follows_the_mission_s_log(tmp_path):
    from lingp_mpc_ros.cli.cmd_demo import MissionLog, mission_steps

    # Lines as the mission node logs them (a run of `lingp demo` with params/nodes.yaml's phases).
    lines = ["[INFO] [1797552949.85] [mission]: ready: spinning /mission",
             "[INFO] [1797552953.70] [mission]: phase 0:collect with linmpc: t = 0.50 .. 80.50 s",
             "[INFO] [1797552990.10] [mission]: GP model version 2 from 7790 samples",
             "[INFO] [1797552991.20] [mission]: phase 1:swap with linmpc: t = 84.00 .. 95.00 s",
             "[INFO] [1797553001.30] [mission]: phase 2:swap with linmpc_lingp: t = 98.50 .. 109.50 s",
             "[INFO] [1797553011.40] [mission]: mission done at t=109.52 s"]
    steps = mission_steps({})
    assert steps == len(lines) - 1  # every line but the ready line is a step
    log = tmp_path / "mission.log"
    out = io.StringIO()
    follow = MissionLog(log, Progress(steps, "lingp demo", stream=out))
    follow.poll()  # no log yet
    with log.open("w") as f:
        f.write("\n".join(lines[:3]) + "\n" + lines[3][:20])  # the fourth line is being written
        f.flush()
        follow.poll()
        assert [line.split(" (")[0] for line in out.getvalue().splitlines()] == [
            "lingp demo [1/5] phase 0:collect with linmpc: t = 0.50 .. 80.50 s",
            "lingp demo [2/5] GP model version 2 from 7790 samples"]
        f.write(lines[3][20:] + "\n" + "\n".join(lines[4:]) + "\n")
    follow.poll()
    assert out.getvalue().splitlines()[-1].startswith("lingp demo [5/5] mission done at t=109.52 s")
    assert len(out.getvalue().splitlines()) == 5
