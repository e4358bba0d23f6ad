"""The reference study shipped with the package: the rows behind the committed summaries.

``python -m aocs campaign --study`` runs the thesis' two campaigns (2 × 7 cases × 150
runs) and the uncertain campaign with thresholds calibrated on uncertain runs, writes the
summary tables under ``campaigns/`` and refreshes the copy of their rows kept here, in
``aocs/data/reference_study/`` (the same layout as a results folder, about 0.15 MB per
150-run case), with a manifest of what made them: the fingerprints of the code that
produces a row, of the study case and of both calibrations, and the wall time.

The chapter notebooks read campaigns with :func:`aocs.montecarlo.study.load_or_run`, which takes
these rows when no complete campaign is stored in the results folder and the manifest
matches the installed code, study case and calibration (:func:`status`), so that a fresh
clone shows Tables 5.4-5.6 at once instead of running 2100 runs.

The code fingerprint hashes the tokens of the modules a row depends on, without comments,
docstrings or layout, so a reformatted or re-documented module keeps the shipped rows;
any change of code that could change a number does not.

Examples
--------
>>> from aocs.montecarlo import reference_study
>>> reference_study.status().matches                       # doctest: +SKIP
True
"""

from __future__ import annotations

import datetime
import json
import os
import platform
import shutil
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from aocs._cache import PACKAGE_DIR, code_fingerprint
from aocs.fdi.calibration import calibration_fingerprint, default_calibration
from aocs.model.case import load_case

__all__ = [
    "REFERENCE_DIR",
    "ReferenceStatus",
    "campaign_folder",
    "current_fingerprints",
    "manifest",
    "seconds_per_run_two_cores",
    "status",
    "write",
]

#: Where the shipped rows live (inside the package, so any install has them).
REFERENCE_DIR = PACKAGE_DIR / "data" / "reference_study"

_MANIFEST = "manifest.json"


def current_fingerprints() -> dict[str, str]:
    """The fingerprints of the installed code, study case and the shipped calibrations.

    Returns
    -------
    dict of str to str
        ``code`` (:func:`aocs._cache.code_fingerprint`), ``case``, ``calibration_nominal``,
        ``calibration_uncertain`` (the thesis' design) and ``calibration_robust`` (the
        robust design's, issue 12), 16 hex digits each.
    """
    case = load_case()
    return {
        "code": code_fingerprint(),
        "case": case.fingerprint()[:16],
        "calibration_nominal": calibration_fingerprint(default_calibration(case)),
        "calibration_uncertain": calibration_fingerprint(
            default_calibration(case, uncertain=True)
        ),
        "calibration_robust": calibration_fingerprint(default_calibration(case, fdi="robust")),
    }


def manifest(folder: str | Path = REFERENCE_DIR) -> dict[str, Any] | None:
    """The manifest of a reference study folder, or None when there is none.

    Parameters
    ----------
    folder : str or Path, default :data:`REFERENCE_DIR`
        The folder.

    Returns
    -------
    dict or None
        ``created``, ``command``, ``seed``, ``n_runs``, ``fingerprints`` (``code``,
        ``case``, ``calibration_nominal``, ``calibration_uncertain``), ``campaigns``
        (relative folder -> runs, wall seconds), ``machine``.
    """
    path = Path(folder) / _MANIFEST
    if not path.is_file():
        return None
    return json.loads(path.read_text())


@dataclass(frozen=True)
class ReferenceStatus:
    """Whether the shipped rows can stand for a fresh campaign of the installed code.

    Attributes
    ----------
    matches : bool
        True when every fingerprint of the manifest equals the installed one.
    reason : str
        One line for a notebook: what is used, or why not.
    manifest : dict or None
        The manifest read.
    """

    matches: bool
    reason: str
    manifest: dict[str, Any] | None


def status(folder: str | Path = REFERENCE_DIR) -> ReferenceStatus:
    """Compare the shipped rows' fingerprints with the installed code, case, calibration.

    Parameters
    ----------
    folder : str or Path, default :data:`REFERENCE_DIR`
        The reference folder.

    Returns
    -------
    ReferenceStatus
    """
    found = manifest(folder)
    if found is None:
        return ReferenceStatus(False, f"no reference study under {folder}", None)
    now = current_fingerprints()
    stale = [k for k, v in now.items() if found.get("fingerprints", {}).get(k) != v]
    if stale:
        what = ", ".join(k.replace("_", " ") for k in stale)
        return ReferenceStatus(
            False,
            f"the shipped reference study ({found['created']}) was made with another {what}",
            found,
        )
    return ReferenceStatus(
        True,
        f"shipped reference study of {found['created']} (seed {found['seed']}, "
        f"{found['n_runs']} runs per case), made by this code, study case and calibration",
        found,
    )


#: Wall time per run of the study on the 2-core development machine when no manifest
#: says otherwise (2100 runs in 789.6 s, campaigns/README.md of 2026-12-13).
_SECONDS_PER_RUN_TWO_CORES = 789.6 / 2100


def seconds_per_run_two_cores(folder: str | Path = REFERENCE_DIR) -> float:
    """Wall seconds per campaign run on two cores, as the last reference study took.

    Parameters
    ----------
    folder : str or Path, default :data:`REFERENCE_DIR`
        The reference folder whose manifest holds the measured wall times.

    Returns
    -------
    float
        Total wall time over total runs of the manifest's campaigns (but those decided on
        another's runs, ``simulated_in``), or the 2026-12-13 study's figure when there is
        no manifest.
    """
    found = manifest(folder)
    if not found:
        return _SECONDS_PER_RUN_TWO_CORES
    simulated = [c for c in found["campaigns"].values() if "simulated_in" not in c]
    runs = sum(len(c["kinds"]) * int(found["n_runs"]) for c in simulated)
    wall = sum(float(c["wall_s"]) for c in simulated)
    return wall / runs if runs else _SECONDS_PER_RUN_TWO_CORES


def campaign_folder(uncertain_thresholds: bool, folder: str | Path = REFERENCE_DIR) -> Path:
    """The root of a shipped campaign, in the layout :func:`aocs.montecarlo.campaign.load` reads.

    Parameters
    ----------
    uncertain_thresholds : bool
        The campaign with thresholds calibrated on uncertain runs (kept apart, as in
        :func:`aocs.montecarlo.study.load_or_run`).
    folder : str or Path, default :data:`REFERENCE_DIR`
        The reference folder.

    Returns
    -------
    pathlib.Path
    """
    root = Path(folder)
    return root / "uncertain_thresholds" if uncertain_thresholds else root


def write(
    results: str | Path,
    seed: int,
    n_runs: int,
    campaigns: dict[str, float],
    *,
    command: str,
    fingerprints: dict[str, str] | None = None,
    folder: str | Path = REFERENCE_DIR,
    replace: bool = True,
    simulated_in: dict[str, str] | None = None,
) -> Path:
    """Replace (or add to) the reference study the consolidated campaigns of a results folder.

    Parameters
    ----------
    results : str or Path
        The results folder of the study (``out_dir`` of :func:`aocs.montecarlo.study.study`).
    seed : int
        The campaign seed.
    n_runs : int
        Runs per case.
    campaigns : dict of str to float
        Campaign folder relative to ``results`` (e.g. ``seed2019_nominal``,
        ``uncertain_thresholds/seed2019_uncertain``) -> its wall time, s.
    command : str
        The command that made them, for the manifest.
    fingerprints : dict of str to str, optional
        The fingerprints taken when the study started (:func:`current_fingerprints`); the
        installed ones when omitted.
    folder : str or Path, default :data:`REFERENCE_DIR`
        The reference folder (emptied first, unless ``replace`` is False).
    replace : bool, default True
        False keeps the shipped campaigns and adds these (the robust design's beside the
        thesis', issue 12); the shipped ones must have been made by the same code, case
        and calibrations, and the same seed and run count.
    simulated_in : dict of str to str, optional
        Campaigns decided on the runs of another (``campaign.run(...,
        extra_calibrations=...)``) -> that campaign: their entry says so, with the wall
        time given for them (0: counted in the other's).

    Returns
    -------
    pathlib.Path
        The manifest written.

    Raises
    ------
    FileNotFoundError
        If a campaign has no consolidated rows, or a run is still in a part file.
    RuntimeError
        If the installed code, case or calibration changed since ``fingerprints`` were
        taken: the rows would be credited to code that did not make them; or, when
        adding, if the shipped campaigns were made otherwise.
    """
    now = current_fingerprints()
    if fingerprints is not None and fingerprints != now:
        changed = ", ".join(k for k in now if now[k] != fingerprints.get(k))
        raise RuntimeError(
            f"the {changed} changed while the study ran; the shipped rows were not replaced"
        )
    results, folder = Path(results), Path(folder)
    for rel in campaigns:
        src = results / rel
        if not list(src.glob("*.parquet")) or list(src.glob("*.parts/*")):
            raise FileNotFoundError(f"{src} holds no finished, consolidated campaign")
    staging = folder.with_name(folder.name + ".new")
    shutil.rmtree(staging, ignore_errors=True)
    entries = {}
    kept = manifest(folder) if not replace else None
    if kept is not None:
        old = kept.get("fingerprints", {})
        differ = [k for k in old if old[k] != now.get(k)]
        if differ or (int(kept["seed"]), int(kept["n_runs"])) != (int(seed), int(n_runs)):
            raise RuntimeError(
                f"the shipped reference study was made with another "
                f"{', '.join(differ) or 'seed or run count'}: run the whole study again "
                "instead of adding to it"
            )
        shutil.copytree(folder, staging)
        (staging / _MANIFEST).unlink()
        entries = {k: v for k, v in kept["campaigns"].items() if k not in campaigns}
        for rel in campaigns:
            shutil.rmtree(staging / rel, ignore_errors=True)
    for rel, wall_s in campaigns.items():
        (staging / rel).mkdir(parents=True)
        files = sorted((results / rel).glob("*.parquet"))
        for f in files:
            shutil.copy2(f, staging / rel / f.name)
        entries[rel] = {"kinds": [f.stem for f in files], "wall_s": round(float(wall_s), 1)}
        if rel in (simulated_in or {}):
            entries[rel]["simulated_in"] = simulated_in[rel]
    record = {
        "created": datetime.date.today().isoformat(),
        "command": command if kept is None else f"{kept['command']}; {command}",
        "seed": int(seed),
        "n_runs": int(n_runs),
        "fingerprints": now,
        "campaigns": entries,
        "machine": f"{os.cpu_count()} cores, {platform.machine()}, Python "
        f"{platform.python_version()}",
    }
    (staging / _MANIFEST).write_text(json.dumps(record, indent=2) + "\n")
    shutil.rmtree(folder, ignore_errors=True)
    staging.rename(folder)
    return folder / _MANIFEST
