"""The per-case cache: one helper, declared sections, a fingerprint computed once per case."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

import aocs
from aocs import _cache
from aocs.fdi.estimator import estimator_model
from aocs.model import case as case_module
from aocs.model.guidance import guidance_profile
from aocs.model.scenario import scenario_for

#: One changed value per case section, each valid for the study case.
CHANGES = {
    "simulation": {"simulation.t_end_s": 8000.0},
    "spacecraft": {"spacecraft.mass_kg": 6000.0},
    "wheels": {"wheels.torque_noise_Nm": 0.0},
    "thrusters": {"thrusters.force_noise_N": 0.004},
    "sensors": {"sensors.tachometer_noise_rad_s": 0.2},
    "guidance": {"guidance.sun_exclusion_deg": 40.0},
    "controller": {"controller.settling_s": 90.0},
    "faults": {"faults.t_f_s": [0.0, 6000.0]},
    "uncertainty": {"uncertainty.inertia_rel_sigma": 0.04},
    "fdi": {"fdi.arm_after_s": 50.0},
}


@pytest.fixture(scope="module")
def case():
    return aocs.load_case()


def test_every_section_has_a_change(case):
    assert set(CHANGES) == set(case.to_dict())
    for section, change in CHANGES.items():
        changed = case.with_values(change)
        assert changed.fingerprint((section,)) != case.fingerprint((section,))
        others = tuple(s for s in CHANGES if s != section)
        assert changed.fingerprint(others) == case.fingerprint(others)


def test_cached_per_declared_sections(case):
    calls = []

    @_cache.per_case(("wheels",), maxsize=2)
    def derived(c, scale=1.0):
        calls.append(c)
        return c.wheels.torque_limit_Nm * scale

    assert derived.sections == ("wheels",)
    first = derived(case)
    # another case object with the same wheels (another section changed): the cached value
    assert derived(case.with_values(CHANGES["fdi"])) == first and len(calls) == 1
    # a change of a declared section, or another argument: computed again
    derived(case.with_values({"wheels.torque_limit_Nm": 0.1}))
    derived(case, 2.0)
    assert len(calls) == 3
    # only the two most recent entries are kept: the first was dropped
    derived(case)
    assert len(calls) == 4
    derived.cache_clear()
    derived(case)
    assert len(calls) == 5


def test_the_fingerprint_is_computed_once_per_case(case, monkeypatch):
    fresh = dataclasses.replace(case)
    dumps = []
    real = case_module.json.dumps
    monkeypatch.setattr(
        case_module.json, "dumps", lambda *a, **k: dumps.append(1) or real(*a, **k)
    )
    a = fresh.fingerprint(("wheels", "fdi"))
    b = fresh.fingerprint(("wheels", "fdi"))
    fresh.fingerprint()
    fresh.fingerprint()
    assert a == b and len(dumps) == 2
    assert a == case.fingerprint(("wheels", "fdi"))


def _same(a, b) -> bool:
    """Two derived objects equal field by field (arrays exactly)."""
    if dataclasses.is_dataclass(a):
        return type(a) is type(b) and all(
            _same(getattr(a, f.name), getattr(b, f.name)) for f in dataclasses.fields(a)
        )
    if isinstance(a, np.ndarray) or isinstance(b, np.ndarray):
        return np.array_equal(np.asarray(a), np.asarray(b))
    if isinstance(a, tuple | list):
        return len(a) == len(b) and all(_same(x, y) for x, y in zip(a, b, strict=True))
    return a == b


@pytest.mark.parametrize(
    "derived", [guidance_profile, estimator_model, scenario_for], ids=lambda f: f.__name__
)
def test_the_declared_sections_are_all_a_derived_object_depends_on(case, derived):
    # recomputed without the cache for a case changed in each undeclared section, the
    # object is the same: a stale cache entry can never be returned for a changed case
    base = derived.__wrapped__(case)
    undeclared = [s for s in CHANGES if s not in derived.sections]
    assert undeclared
    for section in undeclared:
        assert _same(derived.__wrapped__(case.with_values(CHANGES[section])), base), section
