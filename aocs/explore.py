"""The notebooks' widgets: the sample-run explorer and the campaign threshold explorer.

The widgets' callbacks are plain methods, so that they are tested without a browser:

- :class:`SampleRunExplorer` -- the ipywidgets explorer of the sample-runs notebook
  (5.3): fault kind, component, magnitude, t_f, seed, uncertainty switch and one
  threshold-scale slider per residual group (re-deciding with
  :func:`aocs.fdi.redecide.rethreshold`);
- :class:`CampaignThresholdExplorer` -- the threshold explorer of the Monte Carlo notebook
  (5.4.1), on a stored campaign (:mod:`aocs.montecarlo.thresholds`).
"""

from __future__ import annotations

import asyncio
import math
from collections.abc import Callable, Iterator, Mapping
from contextlib import contextmanager
from dataclasses import dataclass, field

import numpy as np
import pandas as pd

from aocs._validate import Options, check_parameters
from aocs.fdi.calibration import Calibration, calibration_fingerprint, default_calibration
from aocs.fdi.redecide import GROUPS, group_thresholds, rethreshold
from aocs.model.case import StudyCase, load_case
from aocs.model.faults import FAULT_KINDS, WHEEL_FAULTS, Fault
from aocs.montecarlo.metrics import case_summary
from aocs.montecarlo.thresholds import kept_scales, rethreshold_at_scales, threshold_rates
from aocs.plotting.campaign import roc_figure
from aocs.plotting.sample_runs import GlrOverview, glr_overview
from aocs.simulation import simulate
from aocs.thesis import SAMPLE_FAULTS, SAMPLE_SEED

__all__ = [
    "explorer_fault",
    "threshold_sliders",
    "Scheduler",
    "REDRAW_DELAY_S",
    "SampleRunExplorer",
]

# --------------------------------------------------------------------------- explorer


def explorer_fault(
    kind: str,
    component: int | None = None,
    magnitude: float | None = None,
    t_f_s: float | None = None,
    viscous_magnitude: float | None = None,
) -> Fault:
    """The fault the explorer's controls describe, defaults from the 5.3 sample runs.

    Parameters
    ----------
    kind : str
        One of :data:`aocs.FAULT_KINDS`.
    component : int, optional
        Faulty thruster (1-12) or wheel (1-4); ignored for ``none`` and ``loe``.
    magnitude : float, optional
        The fault magnitude (for ``rw_friction`` the Coulomb factor m_c); ignored for
        ``none``, ``stuck_closed`` and ``stuck_open``.
    t_f_s : float, optional
        Fault time, s.
    viscous_magnitude : float, optional
        Viscous factor m_v of ``rw_friction``.

    Returns
    -------
    Fault
        Not yet validated against the case (:meth:`aocs.Fault.validate`).

    Raises
    ------
    ValueError
        For an unknown kind.
    """
    kind = check_parameters({"kind": kind}, {"kind": Options(FAULT_KINDS)})["kind"]
    sample = SAMPLE_FAULTS[kind]
    if kind == "none":
        return Fault()
    t_f = sample.t_f_s if t_f_s is None else float(t_f_s)
    comp = sample.component if component is None else int(component)
    if kind == "rw_friction":
        return Fault(
            kind,
            component=comp,
            coulomb_magnitude=sample.coulomb_magnitude if magnitude is None else magnitude,
            viscous_magnitude=(
                sample.viscous_magnitude if viscous_magnitude is None else viscous_magnitude
            ),
            t_f_s=t_f,
        )
    if kind in ("stuck_closed", "stuck_open"):
        return Fault(kind, component=comp, t_f_s=t_f)
    mag = sample.magnitude if magnitude is None else float(magnitude)
    if kind == "loe":
        return Fault(kind, magnitude=mag, t_f_s=t_f)
    return Fault(kind, component=comp, magnitude=mag, t_f_s=t_f)


def _status_text(outcome: dict) -> str:
    if outcome["false_alarm"]:
        return f"false alarm at {outcome['first_alarm_s']:.1f} s ({outcome['fired']})"
    if outcome["detected"]:
        return (
            f"detected {outcome['detection_time_s']:.1f} s after the fault, isolated as "
            f"{outcome['isolated_as']} ({outcome['fired']})"
        )
    if outcome["missed"]:
        return "missed: no residual crossed its threshold"
    if not outcome["detectable"] and not math.isnan(outcome["first_alarm_s"]):
        return f"alarm at {outcome['first_alarm_s']:.1f} s"
    return "no alarm" if not outcome["detectable"] else "not detected"


def threshold_sliders(style: dict | None = None, layout=None) -> dict:
    """One threshold-scale slider per residual group (0.1-4 × Table 5.2), for the explorers.

    Parameters
    ----------
    style : dict, optional
        ipywidgets ``style`` of the sliders.
    layout : ipywidgets.Layout, optional
        Their layout.

    Returns
    -------
    dict of str to ipywidgets.FloatSlider
        Keyed by :data:`GROUPS`, each with CSS class ``aocs-threshold``, value 1, updating
        on release (``continuous_update=False``).
    """
    import ipywidgets as w

    extra = {} if layout is None else {"layout": layout}
    sliders = {}
    for g in GROUPS:
        s = w.FloatSlider(
            value=1.0,
            min=0.1,
            max=4.0,
            step=0.05,
            description=f"Υ × {g.replace('_', ' ')}",
            continuous_update=False,
            style=style or {},
            **extra,
        )
        s.add_class("aocs-threshold")
        sliders[g] = s
    return sliders


#: A redraw scheduler: called with the redraw callback, runs it later (see
#: :meth:`SampleRunExplorer.widget`).
Scheduler = Callable[[Callable[[], None]], object]

#: How long the explorers wait after a widget change before they redraw, s; changes
#: within it (key repeat, queued messages) are drawn once.
REDRAW_DELAY_S = 0.05

_STATUS_COLORS = {"error": "#b00020", "warning": "#8a5a00"}


def _later_on_running_loop(delay_s: float) -> Scheduler | None:
    """``call_later`` on the running asyncio loop (a Jupyter kernel's), None without one."""
    try:
        loop = asyncio.get_running_loop()
    except RuntimeError:
        return None
    return lambda callback: loop.call_later(delay_s, callback)


class _Redraws:
    """One redraw per burst of widget changes, and its outcome or error in a status line.

    Observers call :meth:`request`. With a scheduler -- by default the running asyncio
    loop of a Jupyter kernel, :data:`REDRAW_DELAY_S` later -- the redraw is deferred and
    the requests until it runs merge: it draws the widgets' latest values once, and one
    more redraw follows if they change while it draws. Without a scheduler or running
    loop (plain Python, tests) a request redraws at once.

    ``action`` redraws and returns the status text. An exception it raises becomes the
    status (class ``aocs-error``, ``stale`` appended) until a redraw succeeds; the
    outputs keep the last good state. :attr:`notes` (e.g. clamped typed values) prefix
    the next successful status (class ``aocs-warning``).
    """

    def __init__(
        self,
        action: Callable[[], str],
        status,
        stale: str,
        schedule: Scheduler | None = None,
    ) -> None:
        self.action, self.status, self.stale, self.schedule = action, status, stale, schedule
        self.notes: list[str] = []
        self.error: Exception | None = None  # the last redraw's, for its traceback
        self.pending = False
        self._quiet = self._running = self._again = False

    @contextmanager
    def quiet(self) -> Iterator[None]:
        """Ignore requests while the widgets are set by the program, not the user."""
        self._quiet = True
        try:
            yield
        finally:
            self._quiet = False

    def request(self, _change=None) -> None:
        """Ask for a redraw with the widgets' values (the widgets' observer)."""
        if self._quiet:
            return
        if self._running:
            self._again = True
            return
        if self.pending:
            return
        later = self.schedule or _later_on_running_loop(REDRAW_DELAY_S)
        if later is None:
            self.run()
            return
        self.pending = True
        later(self.flush)

    def flush(self) -> None:
        """Run the pending redraw now (nothing to do when none is pending)."""
        if self.pending:
            self.run()

    def run(self) -> None:
        """Redraw now and show the outcome or the error in the status line."""
        self.pending = False
        self._running = True
        try:
            text = self.action()
        except Exception as exc:  # any failure of a callback must reach the user
            self.error = exc
            self.show(f"error: {exc} ({self.stale})", "error")
        else:
            self.error = None
            self.show(
                " — ".join(t for t in (*self.notes, text) if t), "warning" if self.notes else None
            )
            self.notes.clear()
        finally:
            self._running = False
        if self._again:  # the widgets changed while drawing: draw their latest values
            self._again = False
            self.request()

    def show(self, text: str, kind: str | None = None) -> None:
        """Set the status line, styled as ``kind`` (``"error"``, ``"warning"`` or None)."""
        self.status.value = text
        self.status.style.text_color = _STATUS_COLORS.get(kind)
        for k in _STATUS_COLORS:
            (self.status.add_class if k == kind else self.status.remove_class)(f"aocs-{k}")


def _typed_entry(slider, name: str, redraws: _Redraws):
    """The slider (readout hidden) beside an unbounded text box for typed values.

    The sliders' own readout clamps a typed value to min..max in the browser and sends
    nothing when that is the current value, so the kernel never learns of it; an
    unbounded ``IntText``/``FloatText`` sends what was typed, and a value outside the
    range is clamped here with a note in the status line.
    """
    import ipywidgets as w

    text = (w.IntText if isinstance(slider, w.IntSlider) else w.FloatText)(
        value=slider.value, layout=w.Layout(width="80px")
    )
    text.add_class("aocs-entry")
    slider.readout = False
    w.dlink((slider, "disabled"), (text, "disabled"))

    def from_slider(change) -> None:
        text.value = change["new"]

    def from_text(change) -> None:
        value = change["new"]
        used = min(max(value, slider.min), slider.max)
        if used == value:
            slider.value = value  # the slider's observers redraw
            return
        with redraws.quiet():
            slider.value = used
            text.value = used
        redraws.notes.append(
            f"{name} {value:g} is outside {slider.min:g}..{slider.max:g}; using {used:g}"
        )
        redraws.request()  # also when the slider was already at the bound

    slider.observe(from_slider, names="value")
    text.observe(from_text, names="value")
    return w.HBox([slider, text]), text


class _DeferredRedraws:
    """:meth:`flush` and :attr:`pending` of an explorer whose widget redraws deferred."""

    _redraws: _Redraws | None = None  # the widget's, once built

    def flush(self) -> None:
        """Redraw the widget now if a change waits for its deferred redraw.

        The synchronous path for Python callers: after setting widget values in a
        kernel (where redraws are deferred), ``flush()`` draws them at once.
        """
        if self._redraws is not None:
            self._redraws.flush()

    @property
    def pending(self) -> bool:
        """Whether a change of the widget waits for its deferred redraw."""
        return self._redraws is not None and self._redraws.pending


def _show_figure(out, fig, dpi: int = 90) -> None:
    """Replace an ``Output``'s content by the figure (PNG) and close the figure.

    Setting the outputs directly, not ``with out: display(...)``, works with and without
    a kernel and from a deferred callback, so the callbacks are testable outside a
    browser.
    """
    import io

    import matplotlib.pyplot as plt
    from IPython.display import Image

    png = io.BytesIO()
    try:
        fig.savefig(png, format="png", dpi=dpi)
    finally:
        plt.close(fig)
    out.outputs = ()
    out.append_display_data(Image(data=png.getvalue(), format="png"))


@dataclass
class SampleRunExplorer(_DeferredRedraws):
    """The sample-runs explorer (5.3): simulate one run, move the thresholds, redraw.

    Simulation controls (fault kind, component, magnitude, viscous factor, t_f, seed,
    uncertainty) rerun the 9000-s scenario when changed (about a second); the
    threshold-scale sliders only re-decide and redraw, from the recorded GLR
    (:func:`rethreshold`). The callbacks :meth:`simulate` and :meth:`redraw` are plain
    methods that tests call without a browser.

    In the widget, a burst of changes (arrow keys on a slider) is drawn once, with the
    latest values (see :meth:`widget`); an error (e.g. a negative seed) stays in the
    status line, marked stale, until a redraw succeeds; a typed value outside a slider's
    range is clamped with a note in the status line.

    Parameters
    ----------
    case : StudyCase, optional
        The study case; the shipped one when omitted.
    calibration : Calibration, optional
        The thresholds the scales multiply; the case's default when omitted.
    zoom_s : tuple of float, default (-30, 120)
        The zoom window around t_f, s (fault free: around the first alarm, or from
        arming; see :func:`aocs.plotting.sample_runs.glr_overview`).

    Examples
    --------
    >>> ex = SampleRunExplorer()                        # doctest: +SKIP
    >>> ex.simulate("leakage", seed=4242)               # doctest: +SKIP
    >>> fig, status = ex.redraw({"rate": 0.8})          # doctest: +SKIP
    >>> ex.widget()                                     # doctest: +SKIP
    """

    case: StudyCase | None = None
    calibration: Calibration | None = None
    zoom_s: tuple[float, float] = (-30.0, 120.0)
    result: object = field(default=None, init=False, repr=False)
    _overview: GlrOverview | None = field(default=None, init=False, repr=False)

    def __post_init__(self) -> None:
        self.case = load_case() if self.case is None else self.case
        if self.calibration is None:
            self.calibration = default_calibration(self.case)

    def simulate(
        self,
        kind: str,
        component: int | None = None,
        magnitude: float | None = None,
        t_f_s: float | None = None,
        seed: int = SAMPLE_SEED,
        uncertain: bool = False,
        viscous_magnitude: float | None = None,
    ):
        """Simulate the run the controls describe and keep it (traced at every step).

        Parameters
        ----------
        kind, component, magnitude, t_f_s, viscous_magnitude
            See :func:`explorer_fault`.
        seed : int, default 4242
            Run seed.
        uncertain : bool, default False
            Draw the second campaign's uncertainties.

        Returns
        -------
        aocs.simulation.RunResult
            The run.
        """
        fault = explorer_fault(kind, component, magnitude, t_f_s, viscous_magnitude)
        self.result = simulate(
            fault,
            seed=int(seed),
            uncertain=bool(uncertain),
            case=self.case,
            record_every=1,
            calibration=self.calibration,
        )
        return self.result

    def redraw(self, scales: Mapping[str, float] | None = None):
        """Re-decide the kept run for the threshold scales and draw it.

        Parameters
        ----------
        scales : Mapping of str to float, optional
            Threshold scale per group of :data:`GROUPS`.

        Returns
        -------
        (matplotlib.figure.Figure, str)
            The figure of :func:`aocs.plotting.sample_runs.glr_overview` and a one-line
            status (detected / isolated as / false alarm / missed).
        """
        thr, outcome = self._decide(scales)
        fig = glr_overview(self.result, thr, outcome=outcome, zoom_s=self.zoom_s)
        return fig, _status_text(outcome)

    def move_thresholds(self, scales: Mapping[str, float] | None = None):
        """:meth:`redraw`, on the figure drawn last where it can be: what a slider calls.

        The threshold lines and the alarm mark of the last figure of this run move in
        place (:meth:`aocs.plotting.sample_runs.GlrOverview.follow`); a new figure is
        drawn for a new run or when the zoom window moves. The figure returned may thus
        be the one returned before, changed.

        Parameters
        ----------
        scales : Mapping of str to float, optional
            Threshold scale per group of :data:`GROUPS`.

        Returns
        -------
        (matplotlib.figure.Figure, str)
            As for :meth:`redraw`.
        """
        thr, outcome = self._decide(scales)
        view = self._overview
        if view is None or view.result is not self.result or not view.follow(thr, outcome):
            view = self._overview = GlrOverview(self.result, thr, outcome, self.zoom_s)
        return view.figure, _status_text(outcome)

    def _decide(self, scales: Mapping[str, float] | None) -> tuple[np.ndarray, dict]:
        if self.result is None:
            raise ValueError("simulate a run first")
        thr = group_thresholds(self.calibration.thresholds, scales)
        return thr, rethreshold(self.result, thr)

    def widget(
        self, kind: str = "leakage", seed: int = SAMPLE_SEED, schedule: Scheduler | None = None
    ):
        """Build the ipywidgets explorer (simulates the first run).

        Parameters
        ----------
        kind : str, default "leakage"
            Initial fault kind.
        seed : int, default 4242
            Initial seed.
        schedule : callable, optional
            Defers a redraw: called with the redraw callback, runs it later. By default
            :data:`REDRAW_DELAY_S` later on the running asyncio loop (a Jupyter kernel's)
            and at once where no loop runs (plain Python). Changes until it runs merge
            into one redraw of the latest values; :meth:`flush` runs it at once.

        Returns
        -------
        ipywidgets.VBox
            With CSS class ``aocs-explorer``; threshold sliders ``aocs-threshold``, an
            unbounded text box ``aocs-entry`` beside each slider, status label
            ``aocs-status`` (also ``aocs-error`` after an error, ``aocs-warning`` with a
            note), plot output ``aocs-plot``. ``self.controls`` maps names to the
            controls, ``self.entries`` slider names to their text boxes.
        """
        import ipywidgets as w

        kind = check_parameters({"kind": kind}, {"kind": Options(FAULT_KINDS)})["kind"]
        faults = self.case.faults
        style = {"description_width": "150px"}
        layout = w.Layout(width="400px")

        def control(cls, description: str, **kw):
            slider = cls is not w.Dropdown
            extra = {"continuous_update": False} if slider else {}
            return cls(description=description, style=style, layout=layout, **extra, **kw)

        c_kind = control(w.Dropdown, "fault kind", options=list(FAULT_KINDS), value=kind)
        c_comp = control(w.IntSlider, "component", value=1, min=1, max=12)
        c_mag = control(w.FloatSlider, "magnitude", value=0.2, min=0.01, max=0.5, step=0.005)
        c_visc = control(w.FloatSlider, "m_v", value=14.6, min=1.0, max=20.0, step=0.1)
        arm = float(self.case.fdi.arm_after_s)
        c_tf = control(w.FloatSlider, "t_f [s]", value=1000.0, min=arm, max=8900.0, step=0.1)
        c_seed = w.IntText(value=int(seed), description="seed", style=style, layout=layout)
        c_unc = w.Checkbox(value=False, description="uncertainties (5.4.2)")
        sliders = threshold_sliders(style, layout)
        status = w.Label(value="")
        status.add_class("aocs-status")
        out = w.Output()
        out.add_class("aocs-plot")
        kept = {"params": None}  # the simulation controls of the kept run

        def set_ranges(kind: str) -> None:
            sample = SAMPLE_FAULTS[kind]
            c_comp.disabled = kind in ("none", "loe")
            c_comp.max = 4 if kind in WHEEL_FAULTS else self.case.thrusters.count
            if sample.component is not None:
                c_comp.value = sample.component
            ranges = {
                "leakage": faults.leakage_magnitude,
                "loe": faults.loe_magnitude,
                "rw_friction": faults.rw_friction_coulomb_magnitude,
                "rw_tachometer": faults.rw_tachometer_magnitude,
            }
            c_mag.disabled = kind not in ranges
            if kind in ranges:
                lo, hi = ranges[kind]
                c_mag.min, c_mag.max = -1e9, 1e9  # widen first so min <= max throughout
                c_mag.min, c_mag.max = lo + (hi - lo) / 100, hi
                c_mag.step = (hi - lo) / 200
                c_mag.value = (
                    sample.coulomb_magnitude if kind == "rw_friction" else sample.magnitude
                )
            c_visc.disabled = kind != "rw_friction"
            c_tf.disabled = kind == "none"
            if kind != "none":
                c_tf.value = sample.t_f_s

        def wanted() -> dict:
            return {
                "kind": c_kind.value,
                "component": None if c_comp.disabled else c_comp.value,
                "magnitude": None if c_mag.disabled else c_mag.value,
                "t_f_s": None if c_tf.disabled else c_tf.value,
                "seed": c_seed.value,
                "uncertain": c_unc.value,
                "viscous_magnitude": None if c_visc.disabled else c_visc.value,
            }

        def draw() -> str:
            # the controls' latest values: rerun only if a simulation control changed
            params = wanted()
            if self.result is None or params != kept["params"]:
                redraws.show("simulating ...")
                self.simulate(**params)
                kept["params"] = params
            fig, text = self.move_thresholds({g: s.value for g, s in sliders.items()})
            _show_figure(out, fig, dpi=100)
            return text

        redraws = _Redraws(draw, status, "the plot is stale: it shows the last good run", schedule)

        def on_kind(change) -> None:
            with redraws.quiet():
                set_ranges(change["new"])
            redraws.request()

        typed = {"component": c_comp, "magnitude": c_mag, "viscous": c_visc, "t_f_s": c_tf}
        rows, entries = {}, {}
        for name, slider in {**typed, **sliders}.items():
            label = slider.description.replace(" [s]", "")
            rows[name], entries[name] = _typed_entry(slider, label, redraws)
        with redraws.quiet():
            set_ranges(kind)
        c_kind.observe(on_kind, names="value")
        for c in (*typed.values(), c_seed, c_unc, *sliders.values()):
            c.observe(redraws.request, names="value")
        self._redraws = redraws
        redraws.run()
        controls = w.HBox(
            [
                w.VBox([c_kind, *(rows[n] for n in typed), c_seed, c_unc]),
                w.VBox([w.HTML("<b>thresholds (× Table 5.2)</b>"), *(rows[g] for g in sliders)]),
            ]
        )
        box = w.VBox([controls, status, out])
        box.add_class("aocs-explorer")
        self.controls = {
            "kind": c_kind, "component": c_comp, "magnitude": c_mag, "viscous": c_visc,
            "t_f_s": c_tf, "seed": c_seed, "uncertain": c_unc, **sliders,
        }  # fmt: skip
        self.entries = entries
        self.status, self.output = status, out
        return box


# --------------------------------------------------------------------------- campaign explorer

#: The indices of Tables 5.4/5.5 the campaign threshold explorer shows (3.2.2).
EXPLORER_COLUMNS = (
    "detection_pct",
    "miss_detection_pct",
    "false_alarm_pct",
    "equipment_isolation_pct",
    "fault_isolation_pct",
)


@dataclass(eq=False)  # rows is a DataFrame: no field-wise ==
class CampaignThresholdExplorer(_DeferredRedraws):
    """The threshold explorer of the Monte Carlo notebook (5.4.1) over stored campaign rows.

    One scale factor per residual group of :data:`GROUPS` multiplies the calibrated
    thresholds Υ_i (Table 5.2); for each setting the explorer recomputes the indices of
    Tables 5.4/5.5 from the rows, puts them beside the same indices at the calibrated
    thresholds, and draws the ROC curve of
    each group (:func:`aocs.plotting.campaign.roc_figure`) with the current operating
    points marked. Nothing is simulated. At the kept threshold scales
    (:data:`aocs.fdi.outcome.CROSSING_SCALES`, 0.25-4 in steps of 2^(1/3), which the
    rows of this version keep) the indices are exact
    (:func:`aocs.montecarlo.thresholds.rethreshold_at_scales`: what a rerun gives,
    isolation exact when every group has the same scale); at other scales they come
    from the GLR maxima (:func:`threshold_rates`, with the caveats of
    :func:`rethreshold_rows`: false alarm and detection exact for faults whose first
    effect is at t_f, isolation approximated), and also when ``calibration`` is not the
    one the rows were made with. ``exact`` says which the last :meth:`rates` was.
    :meth:`update` is the plain callback that tests call without a browser;
    :meth:`widget` builds the ipywidgets UI around it.

    Parameters
    ----------
    rows : pandas.DataFrame
        Campaign rows with the GLR maxima columns (:func:`aocs.montecarlo.campaign.load`); they
        must include fault-free runs and detectable faulty runs (ROC).
    case : StudyCase, optional
        The study case; the shipped one when omitted.
    calibration : Calibration, optional
        The thresholds the scales multiply; the case's default when omitted.
    kinds : tuple of str, optional
        Fault kinds of the ROC's detection rate (all faulty kinds when omitted).
    title : str, optional
        Title of the ROC figure, e.g. the campaign's name.

    Examples
    --------
    >>> rows = aocs.montecarlo.campaign.load("results", seed=2019)         # doctest: +SKIP
    >>> ex = CampaignThresholdExplorer(rows)                    # doctest: +SKIP
    >>> table, fig = ex.update({"attitude": 2.0})               # doctest: +SKIP
    >>> ex.widget()                                             # doctest: +SKIP
    """

    rows: pd.DataFrame
    case: StudyCase | None = None
    calibration: Calibration | None = None
    kinds: tuple[str, ...] | None = None
    title: str | None = None
    reference: pd.DataFrame = field(default=None, init=False, repr=False)

    def __post_init__(self) -> None:
        self.case = load_case() if self.case is None else self.case
        if self.calibration is None:
            self.calibration = default_calibration(self.case)
        # the rates at scale 1 through the same approximation, so that a difference in
        # the table is the effect of the new thresholds alone
        self.reference = threshold_rates(self.rows, self.calibration.thresholds)
        self.exact = False
        self.table: pd.DataFrame | None = None

    def thresholds(self, scales: Mapping[str, float] | None = None) -> np.ndarray:
        """The thresholds Υ' of the scales (:func:`group_thresholds` of the calibration)."""
        return group_thresholds(self.calibration.thresholds, scales)

    def rates(self, scales: Mapping[str, float] | None = None) -> pd.DataFrame:
        """The indices at the scales beside those at the calibrated thresholds.

        Parameters
        ----------
        scales : Mapping of str to float, optional
            Threshold scale per group of :data:`GROUPS` (left out: 1).

        Returns
        -------
        pandas.DataFrame
            Rows: the cases and ``average``; columns: a MultiIndex ``(index, source)``
            with ``source`` ``"current"`` or ``"calibrated"`` for each of
            :data:`EXPLORER_COLUMNS`, in %.
        """
        kept = kept_scales(self.rows, dict(scales or {}))
        # the kept crossings are relative to the thresholds the rows were made with
        made_with = set(self.rows.get("calibration_fingerprint", pd.Series(dtype=str)).dropna())
        self.exact = kept is not None and made_with == {calibration_fingerprint(self.calibration)}
        if self.exact:
            current = case_summary(
                rethreshold_at_scales(self.rows, self.calibration.thresholds, kept, self.case),
                with_times=False,
            )
            reference = case_summary(self.rows, with_times=False)
        else:
            current = threshold_rates(self.rows, self.thresholds(scales))
            reference = self.reference
        data = {}
        for column in EXPLORER_COLUMNS:
            data[(column, "current")] = current[column].astype(float)
            data[(column, "calibrated")] = reference[column].astype(float)
        frame = pd.DataFrame(data, index=current.index)
        frame.columns = pd.MultiIndex.from_tuples(frame.columns, names=["index", "source"])
        return frame

    def update(self, scales: Mapping[str, float] | None = None):
        """The callback of the sliders: the rates table and the ROC figure of the scales.

        Parameters
        ----------
        scales : Mapping of str to float, optional
            Threshold scale per group of :data:`GROUPS` (left out: 1).

        Returns
        -------
        (pandas.DataFrame, matplotlib.figure.Figure)
            :meth:`rates` and :func:`aocs.plotting.campaign.roc_figure` with the
            operating points of the scales marked.
        """
        scales = dict(scales or {})
        table = self.rates(scales)
        fig = roc_figure(
            self.rows, self.calibration.thresholds, self.kinds, scales=scales, title=self.title
        )
        self.table = table
        return table, fig

    def widget(self, schedule: Scheduler | None = None):
        """Build the ipywidgets explorer: one slider per group, the table, the ROC.

        Parameters
        ----------
        schedule : callable, optional
            Defers a redraw, as in :meth:`SampleRunExplorer.widget`: by default
            :data:`REDRAW_DELAY_S` later on a running asyncio loop (a Jupyter kernel's),
            at once without one; changes until it runs merge into one redraw of the
            latest values; :meth:`flush` runs it at once.

        Returns
        -------
        ipywidgets.VBox
            With CSS class ``aocs-campaign-explorer``; threshold sliders
            ``aocs-threshold`` (0.1-4, applied on release) with an unbounded text box
            ``aocs-entry`` each, status label ``aocs-status`` (errors, clamped typed
            values), rates table output ``aocs-rates``, ROC output ``aocs-plot``.
            ``self.sliders`` maps group to slider, ``self.entries`` group to text box,
            ``self.status``, ``self.table_output`` and ``self.plot_output`` are the
            status and the outputs.
        """
        import ipywidgets as w
        from IPython.display import HTML

        style = {"description_width": "150px"}
        layout = w.Layout(width="360px")
        sliders = threshold_sliders(style, layout)
        reset = w.Button(description="calibrated thresholds")
        status = w.Label(value="")
        status.add_class("aocs-status")
        table_out = w.Output()
        table_out.add_class("aocs-rates")
        plot_out = w.Output()
        plot_out.add_class("aocs-plot")

        def draw() -> str:
            table, fig = self.update({g: s.value for g, s in sliders.items()})
            html = table.to_html(float_format=lambda v: f"{v:.2f}", na_rep="-")
            table_out.outputs = ()
            table_out.append_display_data(HTML(html))
            _show_figure(plot_out, fig)
            return ""

        stale = "the table and the ROC are stale: they show the last good thresholds"
        redraws = _Redraws(draw, status, stale, schedule)

        def on_reset(_button) -> None:
            with redraws.quiet():
                for s in sliders.values():
                    s.value = 1.0
            redraws.request()

        rows, entries = {}, {}
        for g, s in sliders.items():
            rows[g], entries[g] = _typed_entry(s, s.description, redraws)
            s.observe(redraws.request, names="value")
        reset.on_click(on_reset)
        self._redraws = redraws
        redraws.run()
        controls = w.VBox([w.HTML("<b>thresholds (× Table 5.2)</b>"), *rows.values(), reset])
        box = w.VBox([w.HBox([controls, plot_out]), status, table_out])
        box.add_class("aocs-campaign-explorer")
        self.sliders, self.entries, self.status = sliders, entries, status
        self.table_output, self.plot_output = table_out, plot_out
        return box


__all__ += ["EXPLORER_COLUMNS", "CampaignThresholdExplorer"]
