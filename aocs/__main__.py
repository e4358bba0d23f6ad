"""``python -m aocs``: one fault-free 9000-s closed-loop run, with a short summary."""

from __future__ import annotations

import argparse
import time

import aocs
from aocs.isolation import RESIDUAL_NAMES


def main(argv: list[str] | None = None) -> None:
    """Run one closed-loop simulation and print its summary.

    Parameters
    ----------
    argv : list of str, optional
        Command-line arguments: ``--seed N`` and ``--uncertain``.
    """
    parser = argparse.ArgumentParser(prog="python -m aocs", description=__doc__)
    parser.add_argument("--seed", type=int, default=0, help="run seed (default 0)")
    parser.add_argument("--uncertain", action="store_true", help="draw the uncertainties")
    args = parser.parse_args(argv)
    t0 = time.perf_counter()
    run = aocs.simulate(seed=args.seed, uncertain=args.uncertain, record_every=0)
    first = time.perf_counter() - t0
    t0 = time.perf_counter()
    run = aocs.simulate(seed=args.seed, uncertain=args.uncertain, record_every=0)
    again = time.perf_counter() - t0
    case = run.case
    print(
        f"aocs {aocs.__version__}: fault-free run, seed {args.seed}, "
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


if __name__ == "__main__":
    main()
