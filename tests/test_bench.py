"""The benchmark's reduced version runs and prints well-formed figures (no timing asserts)."""

import json
import subprocess
import sys


def test_bench_quick_prints_one_json_figure_per_line():
    out = subprocess.run(
        [sys.executable, "-m", "aocs.bench", "--quick"],
        capture_output=True,
        text=True,
        check=True,
        timeout=600,
    ).stdout
    rows = [json.loads(line) for line in out.splitlines() if line.strip()]
    print(out)
    names = {r["figure"] for r in rows}
    assert {
        "compile_s",
        "closed_loop_run_wall_s",
        "closed_loop_runs_per_s",
        "fdi_run_wall_s",
        "fdi_robust_run_wall_s",
        "fdi_robust_over_thesis",
        "explorer_rerun_s",
        "explorer_redraw_s",
    } <= names
    for r in rows:
        assert set(r) == {"figure", "value", "unit"}
        assert isinstance(r["value"], float) and r["value"] > 0
