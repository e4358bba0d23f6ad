"""Report figures (matplotlib and seaborn), one function per thesis figure family.

Every function returns a :class:`matplotlib.figure.Figure` with labelled, unit-carrying
axes, readable in print. Notebooks call them, and ``python -m aocs.figures`` regenerates
every report figure into ``figures/`` named after the thesis figure it corresponds to.
The submodules follow the thesis' chapters:

- :mod:`aocs.plotting.study_case` -- chapter 3, 5.2 and App. B.1 (layout, RCS envelope,
  guidance, RCS verification);
- :mod:`aocs.plotting.fdi` -- chapter 4 and App. B.2 (signature matrix, estimator
  consistency);
- :mod:`aocs.plotting.sample_runs` -- 5.3 (residuals, GLR, forces of one run);
- :mod:`aocs.plotting.campaign` -- 5.4.1 (sampled parameters, influences, ROC);
- :mod:`aocs.plotting.uncertainty` -- 5.4.2 and App. C.3 (correlations, inertia ranges).
"""

from aocs.plotting.campaign import FIGURE_NUMBERS, detection_influence, sampled_parameters

__all__ = ["FIGURE_NUMBERS", "sampled_parameters", "detection_influence"]
