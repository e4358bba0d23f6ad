"""Report figures (matplotlib and seaborn), one function per thesis figure family.

Every function returns a :class:`matplotlib.figure.Figure` with labelled, unit-carrying
axes, readable in print. Notebooks call them, and ``python -m aocs.figures`` regenerates
every report figure into ``figures/`` named after the thesis figure it corresponds to.
The submodules follow the thesis' chapters, each with a ``report_figures`` function
returning its report figures by file stem:

- :mod:`aocs.plotting.study_case` -- chapter 3, 5.2 and App. B.1 (layout, RCS envelope,
  guidance, RCS verification);
- :mod:`aocs.plotting.fdi` -- chapter 4 and App. B.2 (signature matrix, estimator
  consistency, the GLR explained);
- :mod:`aocs.plotting.sample_runs` -- 5.3 (residuals, GLR, forces and states of one run);
- :mod:`aocs.plotting.campaign` -- 5.4.1 (sampled parameters, influences, ROC curves);
- :mod:`aocs.plotting.uncertainty` -- 5.4.2 and App. C.3 (correlations, inertia ranges).

The figure functions are also importable from here, e.g.
``from aocs.plotting import residuals_and_glr``.
"""

from aocs.fdi.consistency import consistency_table
from aocs.plotting.campaign import FIGURE_NUMBERS, detection_influence, sampled_parameters
from aocs.plotting.fdi import consistency_figure, glr_explained, signature_matrix_figure
from aocs.plotting.sample_runs import (
    faulty_thruster_force,
    glr_overview,
    residuals_and_glr,
    state_signals,
    thruster_forces,
)
from aocs.plotting.study_case import (
    guidance_attitude,
    rcs_cycle_comparison,
    rcs_cycles_comparison,
    rcs_thruster_forces,
    rcs_torque_envelope,
    rcs_torque_per_axis,
    rcs_vv_errors,
    rcs_vv_runs,
    study_case_layout,
)
from aocs.plotting.uncertainty import (
    correlation_heatmap,
    inertia_false_alarm_distributions,
    inertia_pairs_false_alarm,
    inertia_uncertainty_fault_free,
    uncertainty_correlation,
    uncertainty_correlation_per_fault,
    uncertainty_histograms,
)

__all__ = [
    "FIGURE_NUMBERS",
    "sampled_parameters",
    "detection_influence",
    "signature_matrix_figure",
    "consistency_table",
    "consistency_figure",
    "glr_explained",
    "residuals_and_glr",
    "glr_overview",
    "thruster_forces",
    "faulty_thruster_force",
    "state_signals",
    "study_case_layout",
    "rcs_torque_per_axis",
    "rcs_torque_envelope",
    "guidance_attitude",
    "rcs_thruster_forces",
    "rcs_cycle_comparison",
    "rcs_cycles_comparison",
    "rcs_vv_runs",
    "rcs_vv_errors",
    "uncertainty_histograms",
    "correlation_heatmap",
    "uncertainty_correlation",
    "uncertainty_correlation_per_fault",
    "inertia_uncertainty_fault_free",
    "inertia_pairs_false_alarm",
    "inertia_false_alarm_distributions",
]
