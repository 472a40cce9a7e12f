"""Progress output: one line per step when not a tty, a bar redrawn in place on a tty."""

from __future__ import annotations

import io
import re

from lingp_mpc_ros.sweep import Progress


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
