"""The conditions of certification as a tuple of named checks, evaluated in a fixed order;
apps above certificates contribute checks through the registry (standards:
``reference_standard`` after ``calibration``)."""

from __future__ import annotations

import pytest

from dynerr_web.certificates import conditions
from dynerr_web.certificates.conditions import (
    CHECKS,
    Check,
    Condition,
    certification_conditions,
    register_check,
    registered_checks,
    unregister_check,
)
from dynerr_web.standards.selectors import reference_standard_check

from .factories import make_done_run, make_tolerance

# Truth: the order certification_conditions listed its conditions in before it was split.
DOCUMENTED_ORDER = (
    "done",
    "calibration",
    "motion",
    "environment",
    "record_length",
    "uncertainty",
    "tolerance_model",
    "tolerance_profile",
    "tolerance_active",
    "rule_before_run",
    "band",
    "integrity",
    "shared_log",
    "single_certificate",
)


def test_every_check_of_the_app_has_a_name_and_runs_in_the_documented_order():
    assert tuple(c.name for c in CHECKS) == DOCUMENTED_ORDER
    assert all(callable(c.fn) and c.fn.__doc__ for c in CHECKS)
    names = [c.name for c in registered_checks()]
    assert len(names) == len(set(names))
    for name in DOCUMENTED_ORDER:  # the documented order is the module's own
        assert f"``{name}``" in conditions.__doc__


def test_the_standards_app_contributes_its_check_right_after_calibration():
    names = [c.name for c in registered_checks()]
    assert names[names.index("calibration") + 1] == "reference_standard"
    check = next(c for c in registered_checks() if c.name == "reference_standard")
    assert check.fn is reference_standard_check


@pytest.mark.django_db
def test_the_conditions_come_in_the_order_of_the_registered_checks():
    run = make_done_run()
    # fixed after the run (rule_before_run fails, listed anyway), with a band limit
    tol = make_tolerance(run=run, band_lo_hz=0.05, band_hi_hz=0.3, band_sigma_limit_deg=0.8)
    codes = [c.code for c in certification_conditions(run=run, tolerance=tol)]
    order = [c.name for c in registered_checks()]
    assert codes == [name for name in order if name in codes]
    assert codes[:2] == ["done", "calibration"]
    assert set(DOCUMENTED_ORDER) <= set(codes)  # every check applies: done, tolerance, band
    assert codes.index("rule_before_run") < codes.index("integrity")


@pytest.mark.django_db
def test_a_check_another_app_registers_appears_after_the_one_it_follows():
    run = make_done_run()
    seen = []

    def witness(subject):
        """A check of a test app: one failing condition naming the run it saw."""
        seen.append(subject.run.pk)
        return [Condition("witness", False, f"run {subject.run.pk} witnessed")]

    register_check(Check("witness", witness), after="motion")
    try:
        conds = certification_conditions(run=run)
        codes = [c.code for c in conds]
        assert codes[codes.index("motion") + 1] == "witness"
        assert conds[codes.index("witness")] == Condition(
            "witness", False, f"run {run.pk} witnessed"
        )
        assert seen == [run.pk]
        register_check(Check("witness", witness), after="done")  # again: replaces, not adds
        codes = [c.code for c in certification_conditions(run=run)]
        assert codes.count("witness") == 1 and codes[1] == "witness"
    finally:
        unregister_check("witness")
    assert "witness" not in [c.code for c in certification_conditions(run=run)]


def test_a_contributed_check_needs_a_known_anchor_and_its_own_name():
    with pytest.raises(ValueError, match="no certification check"):
        register_check(Check("x", lambda s: []), after="nothing")
    with pytest.raises(ValueError, match="certificates app"):
        register_check(Check("done", lambda s: []), after="motion")
    assert "x" not in [c.name for c in registered_checks()]


@pytest.mark.django_db
def test_a_check_that_does_not_apply_gives_no_condition():
    run = make_done_run()
    codes = {c.code for c in certification_conditions(run=run)}  # no tolerance
    assert not codes & {
        "tolerance_model",
        "tolerance_profile",
        "tolerance_active",
        "rule_before_run",
        "band",
    }
    assert {"done", "record_length", "uncertainty", "integrity"} <= codes
