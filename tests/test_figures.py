"""``python -m aocs.figures`` writes every report figure, named after the thesis figure."""

import pytest

from aocs.figures import GROUPS, main, regenerate
from aocs.montecarlo import campaign
from aocs.plotting import study_case


def test_study_case_figures_are_written_as_png_and_pdf(tmp_path):
    done = regenerate(tmp_path, groups=("study_case",))
    stems = sorted(p.stem for p in done["study_case"])
    assert "fig5_4_rcs_torque_per_axis" in stems and "figB_6_rcs_relative_errors" in stems
    for stem in stems:
        assert (tmp_path / f"{stem}.png").stat().st_size > 10_000
        assert (tmp_path / f"{stem}.pdf").read_bytes()[:5] == b"%PDF-"
    index = (tmp_path / "README.md").read_text()
    assert all(f"`{stem}.png` (study_case)" in index for stem in stems)
    assert study_case.report_figures.__module__ == "aocs.plotting.study_case"


def test_a_partial_regeneration_keeps_the_other_groups_in_the_index(tmp_path, monkeypatch):
    from aocs import figures
    from aocs.plotting import fdi

    drawn = {"study_case": ["fig_a", "fig_b"], "fdi": ["fig_c"]}

    def fake_makers(results, seed):
        import matplotlib.pyplot as plt

        def make(group):
            return lambda: {stem: plt.figure() for stem in drawn[group]}

        return {g: make(g) for g in drawn}

    monkeypatch.setattr(figures, "_makers", fake_makers)
    regenerate(tmp_path, groups=("study_case",), pdf=False)
    regenerate(tmp_path, groups=("fdi",), pdf=False)
    index = (tmp_path / "README.md").read_text()
    for stem, group in (("fig_a", "study_case"), ("fig_b", "study_case"), ("fig_c", "fdi")):
        assert f"- `{stem}.png` ({group})" in index
    assert "earlier run" not in index and "unknown group" not in index
    assert fdi.report_figures.__module__ == "aocs.plotting.fdi"


def test_campaign_groups_are_skipped_without_a_stored_study(tmp_path):
    done = regenerate(tmp_path / "f", groups=("campaign", "uncertainty"), results=tmp_path)
    assert all("python -m aocs campaign --study" in why for why in done.values())
    assert not list((tmp_path / "f").glob("*.png"))


def test_campaign_figures_come_from_the_stored_results(tmp_path):
    for uncertain in (False, True):
        campaign.run("all", n_runs=2, uncertain=uncertain, out_dir=tmp_path, workers=1)
    done = regenerate(
        tmp_path / "f", groups=("campaign", "uncertainty"), results=tmp_path, pdf=False
    )
    stems = {p.stem for paths in done.values() for p in paths}
    assert {"fig5_20_leakage_parameters", "fig5_33_rw_tachometer_detection"} <= stems
    assert "isolability_measured" in stems  # beside the structure (issue 15)
    assert {"detectors_roc", "detectors_delay", "thruster_diagnosis_confusion"} <= stems
    assert {"fig5_35_uncertainty_correlation", "fig5_38_inertia_false_alarm_distributions"} <= (
        stems
    )
    assert not list((tmp_path / "f").glob("*.pdf"))


def test_bad_groups_are_refused_before_anything_is_drawn(tmp_path, capsys):
    with pytest.raises(ValueError, match="allowed: " + ", ".join(GROUPS)):
        regenerate(tmp_path, groups=("study",))
    with pytest.raises(SystemExit) as exc:
        main(["--out", str(tmp_path), "--groups", "study"])
    assert exc.value.code == 2 and "unknown figure group" in capsys.readouterr().err
    assert not list(tmp_path.iterdir())
