"""The ``aocs`` command: one entry point with a subcommand per task.

::

    aocs run [--seed N] [--uncertain]     one closed-loop run and its summary
    aocs campaign [--kind K] [--study]    Monte Carlo campaigns, the reference study
    aocs calibrate [--runs N]             the GLR calibration on fault-free runs (5.2)
    aocs reconstruction [--only NAME]     the sensitivity study of the reconstructed values
    aocs figures [--groups G]             the report figures into figures/
    aocs bench [--quick]                  the speed figures, as JSON lines

``python -m aocs <subcommand>`` is the same; ``aocs <subcommand> --help`` lists its
options.
"""

from __future__ import annotations

import argparse
import sys
import time
from collections.abc import Callable, Sequence

from aocs import bench, figures
from aocs._version import __version__
from aocs.fdi.isolation import RESIDUAL_NAMES
from aocs.montecarlo import attribution, calibrate, reconstruction, study
from aocs.simulation import simulate

__all__ = ["COMMANDS", "main", "run"]


def run(argv: list[str] | None = None) -> None:
    """``aocs run``: one fault-free 9000-s closed-loop run, with a short summary.

    Parameters
    ----------
    argv : list of str, optional
        Command-line arguments: ``--seed N`` and ``--uncertain``.
    """
    parser = argparse.ArgumentParser(
        prog="aocs run", description="One fault-free closed-loop run, with a short summary."
    )
    parser.add_argument("--seed", type=int, default=0, help="run seed (default 0)")
    parser.add_argument("--uncertain", action="store_true", help="draw the uncertainties")
    args = parser.parse_args(argv)
    t0 = time.perf_counter()
    run = simulate(seed=args.seed, uncertain=args.uncertain, record_every=0)
    first = time.perf_counter() - t0
    t0 = time.perf_counter()
    run = simulate(seed=args.seed, uncertain=args.uncertain, record_every=0)
    again = time.perf_counter() - t0
    case = run.case
    print(
        f"aocs {__version__}: fault-free run, seed {args.seed}, "
        f"{'with' if args.uncertain else 'without'} uncertainties, "
        f"{case.simulation.t_end_s:.0f} s at {case.simulation.dt_s} s steps"
    )
    rms = run.pointing_rms_arcsec
    print(
        f"  pointing error RMS in the observation phases [arcsec]: "
        f"X {rms[0]:.3f}  Y {rms[1]:.3f}  Z {rms[2]:.3f}"
    )
    print(
        f"  largest wheel speed {run.max_wheel_speed_rad_s:.1f} rad/s "
        f"(limit {case.wheels.speed_limit_rad_s}), largest wheel command "
        f"{run.max_wheel_command_Nm:.4f} N m (limit {case.wheels.torque_limit_Nm})"
    )
    fired = [n for n, t in zip(RESIDUAL_NAMES, run.first_cross_s, strict=True) if t >= 0]
    print("  FDI: " + (f"alarms on {', '.join(fired)}" if fired else "no alarm"))
    print(
        f"  wall time: first call {first:.2f} s (compilation or cache load, scenario), "
        f"next call {again:.3f} s"
    )


#: The subcommands: name -> (function of the remaining arguments, one-line help).
COMMANDS: dict[str, tuple[Callable[[list[str]], object], str]] = {
    "run": (run, "one fault-free closed-loop run and its summary"),
    "campaign": (study.main, "Monte Carlo campaigns of the study case, or --study"),
    "calibrate": (calibrate.main, "calibrate the GLR on fault-free runs (5.2)"),
    "reconstruction": (
        reconstruction.main,
        "how far each reconstructed value's alternatives lie from the thesis",
    ),
    "attribution": (
        attribution.main,
        "which uncertainty source raises the second campaign's false alarms",
    ),
    "figures": (figures.main, "regenerate the report figures"),
    "bench": (bench.main, "the speed figures as JSON lines"),
}


def main(argv: Sequence[str] | None = None) -> int:
    """Run the ``aocs`` command line.

    Parameters
    ----------
    argv : sequence of str, optional
        The subcommand and its arguments (default: ``sys.argv[1:]``).

    Returns
    -------
    int
        The exit status (0, or the subcommand's own).
    """
    argv = list(sys.argv[1:] if argv is None else argv)
    parser = argparse.ArgumentParser(
        prog="aocs",
        description="The AOCS FDI workbench.",
        epilog="subcommands:\n"
        + "\n".join(f"  {name:<10} {text}" for name, (_, text) in COMMANDS.items())
        + "\n\n'aocs <subcommand> --help' lists the options of one.",
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    parser.add_argument("--version", action="version", version=f"aocs {__version__}")
    parser.add_argument("command", choices=list(COMMANDS), metavar="subcommand")
    parser.parse_args(argv[:1])
    status = COMMANDS[argv[0]][0](argv[1:])
    return status if isinstance(status, int) else 0
