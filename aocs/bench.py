"""Benchmark: ``python -m aocs.bench [--quick]`` prints one JSON object per line.

Each line is ``{"figure": name, "value": number, "unit": unit}``. Figures:

- ``kernel_compiled_at_install``: 1 if runs use the closed-loop kernel compiled at
  install (:mod:`aocs.compiled_kernel`), 0 if numba compiles it at first use;
- ``cold_compile_s``: the first ``aocs.simulate`` call in a fresh process with an empty
  cache (``AOCS_CACHE_DIR`` a new folder): every kernel compiled (but the closed loop's
  where it was compiled at install), the scenario built, the first thing a new user
  waits for (issue 13; not with ``--quick``); ``cold_compile_jitted_s`` the same with
  the closed loop jitted too (``AOCS_KERNEL=jit``);
- ``compile_s``: the first ``aocs.simulate`` call in a fresh process (numba compilation,
  or loading it from the on-disk cache, plus the scenario from its cache);
- ``fresh_process_first_run_s``: import plus that first call, the start-up a user sees;
- ``closed_loop_run_wall_s``: one 9000-s run of dynamics, sensors, guidance, RCS,
  control and wheels (``fdi=False``), no traces, after warm-up, median of 5
  (``--quick``: 3);
- ``closed_loop_runs_per_s``: runs per second of such runs on all cores (process pool);
- ``fdi_run_wall_s``: one 9000-s run with the FDI system in the loop, no traces (the
  campaign path), median of 5;
- ``fdi_run_traced_wall_s``: the same with every step recorded and the DataFrame built
  (the notebook path);
- ``fdi_robust_run_wall_s``: ``fdi_run_wall_s`` with the robust FDI design
  (``fdi="robust"``, issue 12) in the loop, measured in the same call (the two designs'
  runs alternated seed by seed), and its ratio to the thesis' design,
  ``fdi_robust_over_thesis``;
- ``kernel_allocations_per_step`` and ``kernel_robust_allocations_per_step``: numba
  arrays allocated per step of an untraced 9000-s FDI run of each design (counted by
  numba's ``NUMBA_NRT_STATS`` in a fresh process, the run's set-up included; issue 13);
- ``fdi_batch150_wall_s``: 150 FDI runs on all cores (``--quick``: 12 runs, scaled to
  150 and reported as ``fdi_batch150_estimate_wall_s``);
- ``campaign_runs_per_s`` and ``campaign_peak_rss_mb``: a 150-run leakage campaign through
  ``aocs.montecarlo.campaign.run`` into a temporary folder (``--quick``: 8 runs), with the peak
  resident memory of the whole process tree (sampled every 0.2 s), and
  ``campaign_cpu_efficiency``: the rows' summed run wall times over workers × wall, the
  share of the workers' time spent simulating;
- ``stage_<name>_us_per_step``: µs per 0.1-s step of each stage of the closed-loop kernel
  with the thesis' FDI design (:mod:`aocs.stage_profile`: truth, sensors, rcs,
  wheel_command, filter_propagation, measurement_update, residuals_glr, detectors (the
  CUSUM and group GLRs of issue 15, a difference of two timings), recording, other, and
  kernel, the whole untraced step), and ``stage_robust_<name>_us_per_step`` of the
  robust design's filter stages and kernel (not with ``--quick``);
- ``explorer_rerun_s`` and ``explorer_redraw_s``: the sample-run explorer's callbacks
  (:class:`aocs.explore.SampleRunExplorer`): a simulation control changed (a traced
  9000-s run) and a threshold slider moved (re-decide and draw the figure, not yet
  rendered by the browser), medians of 7 changes after a first run (the first two or
  three reruns also make the trace memory the later ones reuse);
  ``explorer_threshold_move_s``: what the widget does for a threshold slider
  (re-decide, move the shown figure's lines,
  :meth:`~aocs.explore.SampleRunExplorer.move_thresholds`, and render its PNG);
- ``basilisk_run_wall_s`` and ``fdi_run_over_basilisk`` (only where Basilisk is
  installed, ``pip install bsk``): the Basilisk dynamics-and-control run of the study
  case's spacecraft and scenario length (:mod:`aocs.basilisk_reference`), its
  ``ExecuteSimulation`` alone, and the ratio to it of the FDI run timed as
  ``fdi_run_wall_s`` (the whole ``aocs.simulate`` call), the two alternated, medians of 3
  (``--quick``: 1; issue 13's goal: ≤ 0.4);
- ``study_wall_s`` and ``study_robust_wall_s`` (only with ``--study``): each design's study
  of the thesis' two campaigns, 150 runs a case, 2100 runs (the thesis design's optional
  third campaign, with thresholds calibrated on uncertain runs, not included), with
  ``study_runs_per_s`` and ``study_robust_runs_per_s`` (issue 13's goal: ≤ 300 s each).

Later issues add their figures the same way, as functions registered in ``FIGURES``.
"""

from __future__ import annotations

import argparse
import io
import itertools
import json
import os
import statistics
import subprocess
import sys
import time
from collections.abc import Callable, Iterator
from concurrent.futures import ProcessPoolExecutor
from pathlib import Path

import aocs
from aocs import compiled_kernel
from aocs._validate import Integer, Options, check_parameters
from aocs.basilisk_reference import basilisk_run_wall_s
from aocs.explore import SampleRunExplorer
from aocs.fdi.designs import FDI_CHOICES
from aocs.model.faults import FAULT_KINDS
from aocs.montecarlo import campaign, study
from aocs.stage_profile import stage_profile

__all__ = ["main", "FIGURES", "run_allocations"]

Figure = tuple[str, float, str]


def _cold_compile(quick: bool) -> Iterator[Figure]:
    import tempfile

    # 1 if runs use the kernel compiled at install (aocs.compiled_kernel), 0 if jitted
    yield "kernel_compiled_at_install", float(compiled_kernel.status() == "compiled"), "-"
    if quick:
        return  # a minute of compilation: only the full benchmark
    code = (
        "import time, aocs; t0 = time.perf_counter(); aocs.simulate(seed=0, record_every=0); "
        "print(time.perf_counter() - t0)"
    )
    # as a new user meets it, and with the kernel jitted (no compiled kernel, or an
    # install that could not build one)
    for name, kernel in (("cold_compile_s", ""), ("cold_compile_jitted_s", "jit")):
        with tempfile.TemporaryDirectory() as empty:
            env = {k: v for k, v in os.environ.items() if k != "NUMBA_CACHE_DIR"}
            env.update(AOCS_CACHE_DIR=empty, AOCS_KERNEL=kernel)
            out = subprocess.run(
                [sys.executable, "-c", code], capture_output=True, text=True, check=True, env=env
            ).stdout.split()
        yield name, float(out[-1]), "s"


def _fresh_process(_: bool) -> Iterator[Figure]:
    code = (
        "import time; t0 = time.perf_counter(); import aocs; t1 = time.perf_counter(); "
        "aocs.simulate(seed=0, record_every=0); t2 = time.perf_counter(); "
        "print(t1 - t0, t2 - t1)"
    )
    out = subprocess.run(
        [sys.executable, "-c", code], capture_output=True, text=True, check=True
    ).stdout.split()
    t_import, t_first = float(out[-2]), float(out[-1])
    yield "compile_s", t_first, "s"
    yield "fresh_process_first_run_s", t_import + t_first, "s"


def _run_once(seed: int, record_every: int = 0, fdi: bool | str = True) -> float:
    t0 = time.perf_counter()
    run = aocs.simulate(seed=seed, record_every=record_every, fdi=fdi)
    if record_every:
        run.to_frame()
    return time.perf_counter() - t0


def _median(repeats: int, record_every: int, fdi: bool | str) -> float:
    _run_once(0, record_every, fdi)  # warm-up: compilation and scenario
    return statistics.median(_run_once(s, record_every, fdi) for s in range(1, repeats + 1))


def _paired_medians(repeats: int) -> tuple[float, float]:
    # the two designs' runs alternated seed by seed: a shared machine's drift over the
    # call then reaches both medians alike, not one of them (issue 12's ratio)
    _run_once(0, 0, True)
    _run_once(0, 0, "robust")
    thesis, robust = [], []
    for s in range(1, repeats + 1):
        thesis.append(_run_once(s, 0, True))
        robust.append(_run_once(s, 0, "robust"))
    return statistics.median(thesis), statistics.median(robust)


def _single_run(quick: bool) -> Iterator[Figure]:
    repeats = 3 if quick else 5
    yield "closed_loop_run_wall_s", _median(repeats, 0, False), "s"
    thesis, robust = _paired_medians(repeats)
    yield "fdi_run_wall_s", thesis, "s"
    yield "fdi_run_traced_wall_s", _median(repeats, 1, True), "s"
    yield "fdi_robust_run_wall_s", robust, "s"
    yield "fdi_robust_over_thesis", robust / thesis, "-"


def run_allocations(fdi: bool | str = True, fault: str = "none", record_every: int = 1) -> int:
    """The allocations numba makes in one 9000-s run, counted in a fresh process (issue 13).

    numba counts its allocations only if told so before it is imported
    (``NUMBA_NRT_STATS=1``), hence the process of its own, and sees only the jitted
    kernel's (``AOCS_KERNEL=jit``: the compiled one has its own runtime,
    :mod:`aocs.compiled_kernel`; both are compiled from the same code). A first run
    compiles or loads the kernel; the count is that of a second, seed 1: the few hundred
    arrays of its set-up, plus any made in the step loop.

    Parameters
    ----------
    fdi : bool or str, default True
        The FDI design (:data:`aocs.fdi.designs.FDI_DESIGNS`).
    fault : str, default "none"
        The fault kind (:data:`aocs.FAULT_KINDS`), with the explorer's defaults
        (:func:`aocs.explore.explorer_fault`).
    record_every : int, default 1
        As for :func:`aocs.simulate`.

    Returns
    -------
    int
        Allocations in the second run.

    Raises
    ------
    ValueError
        For an ``fdi``, fault kind or ``record_every`` outside its domain, before anything
        runs.
    """
    checked = check_parameters(
        {"fdi": fdi, "fault": fault, "record_every": record_every},
        {"fdi": FDI_CHOICES, "fault": Options(FAULT_KINDS), "record_every": Integer(0)},
    )
    code = (
        "import aocs; from aocs.explore import explorer_fault; "
        "from numba.core.runtime import rtsys; "
        "kw = dict(fdi={fdi!r}, record_every={every!r}); "
        "aocs.simulate(seed=0, **kw); a = rtsys.get_allocation_stats().alloc; "
        "aocs.simulate(explorer_fault({fault!r}), seed=1, **kw); "
        "print(rtsys.get_allocation_stats().alloc - a)"
    ).format(fdi=checked["fdi"], every=checked["record_every"], fault=checked["fault"])
    out = subprocess.run(
        [sys.executable, "-c", code],
        capture_output=True,
        text=True,
        check=True,
        env=dict(os.environ, NUMBA_NRT_STATS="1", AOCS_KERNEL="jit"),
    ).stdout.split()
    return int(out[-1])


def _allocations(_: bool) -> Iterator[Figure]:
    n_steps = aocs.load_case().simulation.n_steps
    for name, fdi in (("", True), ("_robust", "robust")):
        # the run's set-up allocates a few hundred arrays: a rounding error per step
        yield f"kernel{name}_allocations_per_step", run_allocations(fdi) / n_steps, "1"


def _no_fdi(seed: int) -> float:
    return _run_once(seed, 0, False)


def _pool_wall(fn: Callable[[int], float], n: int, workers: int) -> float:
    # the initializer warms every worker (compilation cache, scenario) before timing
    with ProcessPoolExecutor(workers, initializer=fn, initargs=(0,)) as pool:
        t0 = time.perf_counter()
        list(pool.map(fn, range(100, 100 + n)))
        return time.perf_counter() - t0


def _batch(quick: bool) -> Iterator[Figure]:
    workers = os.cpu_count() or 1
    n = 4 * workers if quick else 20 * workers
    yield "closed_loop_runs_per_s", n / _pool_wall(_no_fdi, n, workers), "1/s"
    n_fdi = 12 if quick else 150
    wall = _pool_wall(_run_once, n_fdi, workers)
    name = "fdi_batch150_estimate_wall_s" if quick else "fdi_batch150_wall_s"
    yield name, wall * 150 / n_fdi, "s"
    yield "batch_workers", float(workers), "processes"


class _PeakRss:
    """Peak resident memory of this process and its children, sampled in a thread."""

    def __enter__(self) -> _PeakRss:
        import threading

        import psutil

        self.peak = 0
        self._stop = threading.Event()
        me = psutil.Process()

        def sample() -> None:
            while not self._stop.is_set():
                total = 0
                for p in [me, *me.children(recursive=True)]:
                    try:
                        total += p.memory_info().rss
                    except psutil.Error:
                        pass
                self.peak = max(self.peak, total)
                self._stop.wait(0.2)

        self._thread = threading.Thread(target=sample, daemon=True)
        self._thread.start()
        return self

    def __exit__(self, *exc: object) -> None:
        self._stop.set()
        self._thread.join()


def _campaign(quick: bool) -> Iterator[Figure]:
    import tempfile

    n = 8 if quick else 150
    workers = os.cpu_count() or 1
    with tempfile.TemporaryDirectory() as tmp, _PeakRss() as rss:
        t0 = time.perf_counter()
        rows = campaign.run("leakage", n_runs=n, out_dir=tmp, progress=False, workers=workers)
        wall = time.perf_counter() - t0
        size = sum(p.stat().st_size for p in Path(tmp).rglob("*.parquet"))
    yield "campaign_runs_per_s", n / wall, "1/s"
    yield "campaign_cpu_efficiency", float(rows["wall_s"].sum()) / (workers * wall), "-"
    yield "campaign_peak_rss_mb", rss.peak / 2**20, "MB"
    yield "campaign_result_file_mb", size / 2**20, "MB"


def _study() -> Iterator[Figure]:
    import tempfile

    # each design's two campaigns of 150 runs a case (2100 runs), into a temporary folder:
    # the thesis' design without its third, optional campaign (thresholds calibrated on
    # uncertain runs, 1050 more runs), which the robust design does not have
    for design, name in (("thesis", "study"), ("robust", "study_robust")):
        with tempfile.TemporaryDirectory() as tmp:
            t0 = time.perf_counter()
            study.study(150, out_dir=tmp, progress=False, uncertain_thresholds=False, fdi=design)
            wall = time.perf_counter() - t0
        yield f"{name}_wall_s", wall, "s"
        yield f"{name}_runs_per_s", 2 * 7 * 150 / wall, "1/s"


def _basilisk(quick: bool) -> Iterator[Figure]:
    try:
        import Basilisk  # noqa: F401
    except ImportError:  # the yardstick is optional: no figure without it
        return
    _run_once(0, 0, True)  # warm-up: compilation and scenario
    ours, theirs = [], []
    for s in range(1, (1 if quick else 3) + 1):
        theirs.append(basilisk_run_wall_s())
        ours.append(_run_once(s, 0, True))
    basilisk = statistics.median(theirs)
    yield "basilisk_run_wall_s", basilisk, "s"
    yield "fdi_run_over_basilisk", statistics.median(ours) / basilisk, "-"


def _explorer(quick: bool) -> Iterator[Figure]:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    ex = SampleRunExplorer()
    ex.simulate("leakage")  # warm-up
    reruns, redraws = [], []
    # seven changes, as in a user's first minute: the first two or three also make the
    # trace memory that the later ones reuse (aocs.core.closed_loop._TraceMemory)
    for i in range(7):
        t0 = time.perf_counter()
        ex.simulate("leakage", seed=4242 + i)
        reruns.append(time.perf_counter() - t0)
        t0 = time.perf_counter()
        fig, _ = ex.redraw({"rate": 1.0 + 0.5 * i})
        redraws.append(time.perf_counter() - t0)
        plt.close(fig)
    yield "explorer_rerun_s", statistics.median(reruns), "s"
    yield "explorer_redraw_s", statistics.median(redraws), "s"
    # a threshold slider's whole response in the widget: re-decide, move the lines of
    # the figure shown, and render it to the PNG the browser gets
    fig, _ = ex.move_thresholds()
    moves = []
    for i in range(3):
        t0 = time.perf_counter()
        fig, _ = ex.move_thresholds({"rate": 0.5 + 0.5 * i})
        fig.savefig(io.BytesIO(), format="png", dpi=100)
        moves.append(time.perf_counter() - t0)
    plt.close(fig)
    yield "explorer_threshold_move_s", statistics.median(moves), "s"


def _stages(quick: bool) -> Iterator[Figure]:
    steps = 5_000 if quick else 20_000
    for name, value in stage_profile(True, steps).items():
        yield f"stage_{name}_us_per_step", value, "us"
    if quick:
        return
    robust = stage_profile("robust", steps)
    for name in ("filter_propagation", "measurement_update", "other", "kernel"):
        yield f"stage_robust_{name}_us_per_step", robust[name], "us"


#: The benchmark's figure producers, in print order; each takes ``quick``.
FIGURES: list[Callable[[bool], Iterator[Figure]]] = [
    _cold_compile,
    _fresh_process,
    _single_run,
    _basilisk,
    _allocations,
    _batch,
    _campaign,
    _explorer,
    _stages,
]


def main(argv: list[str] | None = None) -> None:
    """Run the benchmark and print one JSON line per figure.

    Parameters
    ----------
    argv : list of str, optional
        Command-line arguments (``--quick`` for the reduced version of the test suite).
    """
    parser = argparse.ArgumentParser(prog="aocs bench", description=__doc__)
    parser.add_argument("--quick", action="store_true", help="reduced repeats and batch")
    parser.add_argument("--study", action="store_true", help="also time the full study")
    args = parser.parse_args(argv)
    figures = (fig for producer in FIGURES for fig in producer(args.quick))
    for name, value, unit in itertools.chain(figures, _study() if args.study else ()):
        print(json.dumps({"figure": name, "value": round(value, 4), "unit": unit}), flush=True)


if __name__ == "__main__":
    main()
