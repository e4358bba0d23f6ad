"""The benchmark's reduced version runs and prints well-formed figures (no timing asserts)."""

import json
import subprocess
import sys

import pytest

from aocs.stage_profile import STAGES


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
        "kernel_allocations_per_step",
        "kernel_robust_allocations_per_step",
        "explorer_rerun_s",
        "explorer_redraw_s",
        "explorer_threshold_move_s",
        "campaign_cpu_efficiency",
        "kernel_compiled_at_install",
        "stage_kernel_us_per_step",
        *(f"stage_{s}_us_per_step" for s in STAGES),
    } <= names
    for r in rows:
        assert set(r) == {"figure", "value", "unit"}
        assert isinstance(r["value"], float)
        if r["figure"] == "kernel_compiled_at_install":
            assert r["value"] in (0.0, 1.0)
            continue
        # differences of measured times (the kernel's remainder, what recording adds, the
        # detectors beyond the GLR's window sums) may come out either side of 0 on a busy
        # machine
        if r["figure"] not in (
            "stage_other_us_per_step",
            "stage_recording_us_per_step",
            "stage_detectors_us_per_step",
        ):
            assert r["value"] > 0, r


@pytest.mark.parametrize(("kwargs", "match"), [({"fdi": False}, "fdi"), ({"steps": 1}, "steps")])
def test_the_stage_profile_refuses_bad_input(kwargs, match):
    from aocs.stage_profile import stage_profile

    with pytest.raises(ValueError, match=match):
        stage_profile(**kwargs)
