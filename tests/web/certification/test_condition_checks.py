"""The conditions of certification as a tuple of named checks, evaluated in a fixed order
(the reference standards' check, once contributed from above, is now one entry of ``CHECKS``
right after ``calibration``)."""

from __future__ import annotations

import pytest

from dynerr_web.certification import conditions
from dynerr_web.certification.conditions import (
    CHECKS,
    Check,
    Condition,
    certification_conditions,
    reference_standard_check,
)

from .factories import make_done_run, make_tolerance

# Truth: the order certification_conditions listed its conditions in before it was split.
DOCUMENTED_ORDER = (
    "done",
    "calibration",
    "reference_standard",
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
    names = [c.name for c in CHECKS]
    assert len(names) == len(set(names))
    for name in DOCUMENTED_ORDER:  # the documented order is the module's own
        assert f"``{name}``" in conditions.__doc__


def test_the_reference_standards_are_checked_right_after_calibration():
    names = [c.name for c in CHECKS]
    assert names[names.index("calibration") + 1] == "reference_standard"
    check = next(c for c in CHECKS if c.name == "reference_standard")
    assert check.fn is reference_standard_check


@pytest.mark.django_db
def test_the_conditions_come_in_the_order_of_the_checks():
    run = make_done_run()
    # fixed after the run (rule_before_run fails, listed anyway), with a band limit
    tol = make_tolerance(run=run, band_lo_hz=0.05, band_hi_hz=0.3, band_sigma_limit_deg=0.8)
    codes = [c.code for c in certification_conditions(run=run, tolerance=tol)]
    order = [c.name for c in CHECKS]
    assert codes == [name for name in order if name in codes]
    assert codes[:2] == ["done", "calibration"]
    # every check applies (done, tolerance, band) but the standards': the bench has none
    assert set(DOCUMENTED_ORDER) - {"reference_standard"} <= set(codes)
    assert codes.index("rule_before_run") < codes.index("integrity")


@pytest.mark.django_db
def test_a_check_added_to_checks_is_evaluated_at_its_place(monkeypatch):
    run = make_done_run()
    seen = []

    def witness(subject):
        """A new check: one failing condition naming the run it saw."""
        seen.append(subject.run.pk)
        return [Condition("witness", False, f"run {subject.run.pk} witnessed")]

    at = [c.name for c in CHECKS].index("motion") + 1
    monkeypatch.setattr(
        conditions, "CHECKS", (*CHECKS[:at], Check("witness", witness), *CHECKS[at:])
    )
    conds = certification_conditions(run=run)
    codes = [c.code for c in conds]
    assert codes[codes.index("motion") + 1] == "witness"
    assert conds[codes.index("witness")] == Condition("witness", False, f"run {run.pk} witnessed")
    assert seen == [run.pk]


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
