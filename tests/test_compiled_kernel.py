"""The closed-loop kernel compiled at install: the same numbers, used only where it fits.

Where the install compiled it (``setup.py``), a run through it must equal the jitted
kernel's run to the bit. ``AOCS_REQUIRE_COMPILED_KERNEL=1`` (CI) makes a missing or
unusable compiled kernel a failure rather than a skip.
"""

import os

import numba
import numpy as np
import pytest

import aocs
from aocs import compiled_kernel
from aocs import simulation as sim
from aocs.core import closed_loop
from aocs.explore import explorer_fault


@pytest.fixture
def compiled():
    """The compiled kernel, or a skip (a failure where CI requires it)."""
    if compiled_kernel.status() != "compiled":
        message = f"no compiled kernel in use: {compiled_kernel.status()}"
        if os.environ.get("AOCS_REQUIRE_COMPILED_KERNEL") == "1":
            pytest.fail(message)
        pytest.skip(message)
    return compiled_kernel._COMPILED


def _arguments_of_a_run(monkeypatch, **kw) -> tuple:
    """The arguments ``aocs.simulate`` gives the kernel, taken before it runs."""

    class Taken(Exception):
        pass

    taken = {}

    def take(*args):
        taken["args"] = args
        raise Taken

    with monkeypatch.context() as m:
        m.setattr(sim, "run_closed_loop", take)
        with pytest.raises(Taken):
            aocs.simulate(**kw)
    return taken["args"]


@pytest.mark.parametrize(
    "kw",
    [
        dict(fault=explorer_fault("leakage"), seed=3, record_every=1),
        dict(fault=explorer_fault("rw_friction"), seed=4, fdi="robust", uncertain=True),
        dict(fault=explorer_fault("stuck_open"), seed=5, fdi=False, record_every=5),
        dict(seed=6, fdi="inertia", record_every=50, record_covariance=True),
    ],
    ids=["thesis-leak-traced", "robust-friction-uncertain", "no-fdi", "inertia-covariance"],
)
def test_the_compiled_kernel_gives_the_jitted_kernels_numbers_to_the_bit(
    compiled, monkeypatch, kw
):
    calls = []

    def counted(*args):
        calls.append(1)
        return compiled(*args)

    monkeypatch.setattr(compiled_kernel, "_COMPILED", counted)
    ahead = aocs.simulate(**kw)
    assert calls, "the compiled kernel was not called"
    monkeypatch.setattr(compiled_kernel, "_COMPILED", None)
    jitted = aocs.simulate(**kw)
    assert len(calls) == 1
    np.testing.assert_array_equal(ahead.x_final, jitted.x_final)
    for name in closed_loop.LoopSummary._fields:
        np.testing.assert_array_equal(getattr(ahead.fdi, name), getattr(jitted.fdi, name), name)
    for name in closed_loop.LoopTraces._fields:
        np.testing.assert_array_equal(
            getattr(ahead.traces, name), getattr(jitted.traces, name), name
        )
    assert ahead.outcome() == jitted.outcome()


@pytest.mark.parametrize("fdi", [True, "robust", "rate_unit", "robust_thruster_noise", False])
def test_the_declared_signature_is_that_of_every_designs_runs(monkeypatch, fdi):
    """PARAMETER_ARRAYS, the compiled kernel's types, are those simulate passes."""
    args = _arguments_of_a_run(monkeypatch, seed=1, fdi=fdi, record_every=1)
    assert tuple(numba.typeof(a) for a in args) == compiled_kernel._signature()


def test_a_call_of_other_types_takes_the_jitted_kernel(monkeypatch):
    args = _arguments_of_a_run(monkeypatch, seed=1, record_every=0)
    taken = []
    monkeypatch.setattr(compiled_kernel, "_COMPILED", lambda *a: taken.append("compiled"))
    monkeypatch.setattr(compiled_kernel, "_SIGNATURE", compiled_kernel._signature())
    monkeypatch.setattr(closed_loop, "run_closed_loop", lambda *a: taken.append("jitted"))
    compiled_kernel.run_closed_loop(*args)
    p = args[0]
    # a float32 reference: another numba type, which the compiled code would misread
    other = p._replace(reference=p.reference._replace(q_ref=p.reference.q_ref.astype(np.float32)))
    compiled_kernel.run_closed_loop(other, *args[1:])
    assert taken == ["compiled", "jitted"]


def test_the_extensions_name_changes_with_the_kernel_sources_numba_and_cpu(monkeypatch):
    here = compiled_kernel.extension_name()
    assert here.startswith(compiled_kernel.EXTENSION_PREFIX)
    record = compiled_kernel._record()
    for changes in (
        {"kernel_source_hash": "0123456789abcdef"},
        {"numba": "0.1.0"},
        {"cpu": {"name": "i386", "features": ""}},
    ):
        monkeypatch.setattr(compiled_kernel, "_record", lambda c=changes: {**record, **c})
        assert compiled_kernel.extension_name() != here


def test_an_extension_of_another_build_is_not_loaded(tmp_path, monkeypatch):
    monkeypatch.delenv("AOCS_KERNEL", raising=False)
    assert compiled_kernel._load(tmp_path) == (None, "jitted: no kernel was compiled at install")
    suffix = compiled_kernel._extension_suffix()
    (tmp_path / f"{compiled_kernel.EXTENSION_PREFIX}0123456789abcdef{suffix}").write_bytes(b"")
    kernel, status = compiled_kernel._load(tmp_path)
    assert kernel is None and "other kernel sources" in status and "reinstall" in status
    # one of this process' name that is no extension: refused, not crashed on
    (tmp_path / f"{compiled_kernel.extension_name()}{suffix}").write_bytes(b"not a module")
    kernel, status = compiled_kernel._load(tmp_path)
    assert kernel is None and status.startswith("jitted: the compiled kernel does not load")
    monkeypatch.setenv("AOCS_KERNEL", "jit")
    assert compiled_kernel._load(tmp_path) == (None, "jitted: AOCS_KERNEL=jit")


def test_an_unknown_kernel_choice_is_refused_naming_the_allowed_ones(tmp_path, monkeypatch):
    monkeypatch.setenv("AOCS_KERNEL", "jitted")
    with pytest.raises(ValueError, match=r"AOCS_KERNEL must be unset or empty .* or 'jit'"):
        compiled_kernel._load(tmp_path)
