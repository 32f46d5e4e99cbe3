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


def test_the_notice_starts_a_new_line_below_a_drawn_progress_bar():
    out = io.StringIO()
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
