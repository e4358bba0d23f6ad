"""Progress of a campaign: plain lines for terminals and logs, papermill's terminal."""

from __future__ import annotations

import os
import re
import subprocess
import sys

import nbformat
import pytest

from aocs.montecarlo import campaign

LINE = re.compile(r"^campaign runs: (\d+)/(\d+) \((\d+) %\), .* elapsed.*$", re.MULTILINE)


def test_progress_line_format():
    line = campaign._progress_line
    assert line("campaign runs", 0, 150, 0.2) == "campaign runs: 0/150 (0 %), 0 s elapsed"
    assert line("campaign runs", 37, 150, 41.0, 125.0) == (
        "campaign runs: 37/150 (24 %), 41 s elapsed, ~2 min left"
    )
    assert line("x", 37, 150, 41.0) == "x: 37/150 (24 %), 41 s elapsed"  # not known yet
    assert line("x", 149, 150, 100.0, 0.7) == "x: 149/150 (99 %), 2 min elapsed, ~1 s left"
    assert line("x", 150, 150, 5400.0, 3.0) == "x: 150/150 (100 %), 1.5 h elapsed"


class Clock:
    def __init__(self):
        self.t = 1000.0

    def __call__(self) -> float:
        return self.t


def test_progress_lines_are_throttled():
    clock, out = Clock(), []
    lines = campaign._ProgressLines(5, out.append, desc="runs", interval_s=10.0, clock=clock)
    assert out == ["runs: 0/5 (0 %), 0 s elapsed"]  # a first sign of life
    for t in (1.0, 9.0):  # within the interval: nothing
        clock.t = 1000.0 + t
        lines.update()
    assert len(out) == 1
    clock.t = 1010.0
    lines.update()
    # the 2 runs after the first took 9 s: the 2 left take 9 s
    assert out[-1] == "runs: 3/5 (60 %), 10 s elapsed, ~9 s left"
    clock.t = 1015.0
    lines.update()
    lines.update()
    assert len(out) == 2
    lines.close()  # the end is always written ...
    assert out[-1] == "runs: 5/5 (100 %), 15 s elapsed"
    lines.close()  # ... once
    assert len(out) == 3


def test_the_time_left_leaves_out_the_first_run_and_its_start():
    # the first run also compiled the kernel (60 s); then a run every 2 s
    clock, out = Clock(), []
    lines = campaign._ProgressLines(1000, out.append, interval_s=0.0, clock=clock)
    clock.t += 60.0
    lines.update()
    assert out[-1] == "campaign runs: 1/1000 (0 %), 60 s elapsed"  # no estimate from one run
    for _ in range(9):
        clock.t += 2.0
        lines.update()
    # 990 runs left at 2 s each, not at the 7.8 s each of elapsed / n
    assert out[-1] == "campaign runs: 10/1000 (1 %), 78 s elapsed, ~33 min left"


def test_progress_lines_of_a_stopped_campaign():
    clock, out = Clock(), []
    lines = campaign._ProgressLines(4, out.append, interval_s=10.0, clock=clock)
    clock.t += 3.0
    lines.update()
    lines.update(2)
    clock.t += 3.0
    lines.close()
    assert out == [
        "campaign runs: 0/4 (0 %), 0 s elapsed",
        # 2 runs in the 3 s after the first: the last one takes 1.5 s
        "campaign runs: 3/4 (75 %), 6 s elapsed, ~2 s left, stopped",
    ]


def test_run_writes_lines_to_stderr(tmp_path, capsys):
    # stderr is not a terminal here (pytest captures it): lines and no bar
    campaign.run("none", n_runs=1, workers=1, out_dir=tmp_path, progress=True)
    err = capsys.readouterr().err
    assert [m.group(1, 2) for m in LINE.finditer(err)] == [("0", "1"), ("1", "1")]
    assert "\r" not in err
    campaign.run("none", n_runs=2, workers=1, out_dir=tmp_path / "quiet", progress=False)
    assert capsys.readouterr().err == ""


def test_papermill_terminal_shows_progress_lines(tmp_path):
    pytest.importorskip("papermill")
    out = tmp_path / "results"
    nb = nbformat.v4.new_notebook()
    nb.metadata["kernelspec"] = {"name": "python3", "display_name": "Python 3"}
    nb.cells = [
        nbformat.v4.new_code_cell(
            "from aocs.montecarlo import campaign\n"
            f"rows = campaign.run('leakage', n_runs=4, workers=1, out_dir={str(out)!r})\n"
            "print(len(rows), 'rows')"
        )
    ]
    source, executed = tmp_path / "tiny.ipynb", tmp_path / "tiny.out.ipynb"
    nbformat.write(nb, source)
    # the kernel must see the environment of a real papermill call: ipykernel does not
    # redirect the kernel's file descriptors when it finds PYTEST_CURRENT_TEST
    env = {k: v for k, v in os.environ.items() if k != "PYTEST_CURRENT_TEST"}
    proc = subprocess.run(
        [sys.executable, "-m", "papermill", "--log-output", str(source), str(executed)],
        capture_output=True,
        text=True,
        env=env,
        cwd=tmp_path,
        timeout=600,
    )
    assert proc.returncode == 0, proc.stderr
    counts = [int(m.group(1)) for m in LINE.finditer(proc.stderr)]
    assert len(counts) > 1, proc.stderr
    assert counts[0] == 0 and counts[-1] == 4 and counts == sorted(counts)
    assert all(m.group(2) == "4" for m in LINE.finditer(proc.stderr))
    # the notebook's cell holds the bar and the print, not the lines
    cell = nbformat.read(executed, as_version=4).cells[0]
    texts = [o.get("text", "") for o in cell.outputs if o.output_type == "stream"]
    assert "".join(texts) == "4 rows\n"
    assert not LINE.search(str(cell.outputs))
