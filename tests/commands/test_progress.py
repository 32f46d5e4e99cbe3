import io

import numba
import numpy as np

from casnav.cli import build_parser
from casnav.commands.progress import CompileNotice, ProgressBar


def _fresh_kernel():
    """A kernel numba has not compiled yet (no disk cache), so calling it compiles."""
    @numba.njit(cache=False)
    def twice(x):
        return 2 * x

    return twice


def test_a_compilation_is_announced_once_and_summed_up():
    out = io.StringIO()
    a, b = _fresh_kernel(), _fresh_kernel()
    with CompileNotice(stream=out) as notice:
        a(1.0)
        b(np.int64(1))
        b(np.int64(2))  # (compiled already: no event)
    text = out.getvalue()
    assert notice.kernels == 2 and notice.seconds > 0
    assert text.count("numba is compiling") == 1
    assert text.strip().splitlines()[-1].startswith("casnav: compiled 2 numba kernels in ")


def test_nothing_is_said_when_nothing_is_compiled_or_when_quiet():
    out = io.StringIO()
    k = _fresh_kernel()
    k(1)
    with CompileNotice(stream=out) as notice:
        k(2)  # already compiled for int64
    assert notice.kernels == 0 and out.getvalue() == ""
    with CompileNotice(enabled=False, stream=out) as quiet:
        _fresh_kernel()(1)
    assert quiet.kernels == 0 and out.getvalue() == ""


class _Terminal(io.StringIO):
    def isatty(self):
        return True


def test_the_notice_starts_a_new_line_below_a_drawn_progress_bar():
    out = _Terminal()
    bar = ProgressBar("replay", stream=out)
    bar(1, 10)
    with CompileNotice(stream=out):
        _fresh_kernel()(1)
    bar(2, 10)
    bar.close()
    lines = out.getvalue().split("\n")
    assert lines[0].startswith("\rreplay [") and lines[1].startswith("casnav: numba is compiling")


def test_the_commands_that_run_kernels_ask_for_the_notice():
    p = build_parser()
    for argv in (["demo"], ["replay", "CLIP", "--out", "OUT"], ["bench", "depth"], ["sim", "crossing", "OUT"],
                 ["depth", "L.png", "R.png", "--out", "D.png"], ["run", "sim:crossing"]):
        assert p.parse_args(argv).kernels, argv
    assert not getattr(p.parse_args(["config", "show"]), "kernels", False)


def test_a_terminal_gets_one_redrawn_line():
    out = _Terminal()
    bar = ProgressBar("replay", stream=out)
    for i in range(1, 101):
        bar(i, 100)
    bar.close()
    text = out.getvalue()
    assert bar.terminal and text.count("\n") == 1 and text.endswith("\n")
    assert text.count("\r") >= 2 and "100/100" in text.split("\r")[-1]


def test_a_log_gets_a_plain_line_per_tenth_of_the_work():
    out = io.StringIO()  # a file or a pipe: no terminal
    bar = ProgressBar("replay", stream=out)
    for i in range(1, 91):
        bar(i, 90)
    bar.close()
    lines = out.getvalue().split("\n")
    assert not bar.terminal and "\r" not in out.getvalue() and lines[-1] == ""
    assert len(lines) - 1 == 10 and lines[0].startswith("replay: 9/90 (10 %)")
    assert lines[-2].startswith("replay: 90/90 (100 %)")
    few = io.StringIO()
    bar = ProgressBar("sim", stream=few)
    for i in range(1, 4):  # fewer steps than tenths: each one, once
        bar(i, 3)
    assert [line.split(" (")[0] for line in few.getvalue().splitlines()] == ["sim: 1/3", "sim: 2/3", "sim: 3/3"]
