"""The conditions of certification: a tuple of small named checks, evaluated in a fixed order.

:func:`certification_conditions` says, for a run (against a tolerance), which conditions of a
certificate hold; "Prepare the draft" and the signature are refused while any fails. Each
:class:`Check` has a name and a function of the :class:`Subject` that returns the
:class:`Condition` s it decides (none when it does not apply: the tolerance checks without a
tolerance, the result checks without a result).

The order, printed as it is evaluated (:data:`CHECKS`):

1. ``done`` — the run is done and has its analysis result;
2. ``calibration`` — the bench was in calibration on the test date;
   ``reference_standard`` — each reference standard frozen with the run was in calibration
   and is not found out of tolerance over the run;
3. ``motion`` — the motion the bench achieved matched its program;
4. ``environment`` — within the device model's environmental limits (§6.3.3);
5. ``record_length`` — the record resolves the band assessed;
6. ``uncertainty`` — σ has a finite 95 % interval;
7. ``tolerance_model``, ``tolerance_profile``, ``tolerance_active``, ``rule_before_run``
   (ILAC-G8: the decision rule is chosen before the run), ``band``;
8. ``integrity`` — the result's content hash and the raw files' SHA-256, recomputed now;
9. ``shared_log`` — one log is not the error of two devices;
10. ``single_certificate`` — no other valid certificate or open draft.

A new condition is one named entry of :data:`CHECKS`, at the place it is evaluated.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Iterable
from dataclasses import dataclass
from functools import cached_property
from typing import TYPE_CHECKING, cast

from django.utils import timezone
from django.utils.translation import gettext as _

from dynerr_web.core.wording import motion_check_text
from dynerr_web.lab.standards.models import StandardCalibration
from dynerr_web.lab.standards.selectors import last_good_calibration
from dynerr_web.testing.benchruns import integrity
from dynerr_web.testing.benchruns.environment import environment_check
from dynerr_web.testing.benchruns.models import BenchRun, RunReference, Status
from dynerr_web.testing.benchruns.selectors import shared_log
from dynerr_web.testing.benchruns.summary import ResultSummary

from .models import Certificate, Tolerance

if TYPE_CHECKING:
    from dynerr_web.lab.seastates.models import BenchProgram

__all__ = [
    "BAND_EDGE_RTOL",
    "CHECKS",
    "Check",
    "Condition",
    "Subject",
    "certification_conditions",
    "reference_conditions",
    "result_band_for",
    "run_profile_id",
]

#: Relative tolerance when matching the analysed band with a tolerance's band edges.
BAND_EDGE_RTOL = 0.01


@dataclass(frozen=True)
class Condition:
    """One condition a run must meet to be certified.

    Attributes
    ----------
    code : str
        ``done``, ``calibration``, ``motion``, ``record_length``, ``uncertainty``,
        ``tolerance_model``, ``tolerance_profile``, ``tolerance_active``, ``rule_before_run``,
        ``band``, ``integrity``, ``single_certificate``, ``shared_log``,
        ``reference_standard``, ``environment``.
    ok : bool
    message : str
        What holds, or what fails and what to do (in the current language).
    """

    code: str
    ok: bool
    message: str


@dataclass(frozen=True)
class Subject:
    """What the checks look at: the run, the tolerance (or None), the draft being signed
    (which does not count as another certificate), integrity failures found already."""

    run: BenchRun
    tolerance: Tolerance | None = None
    draft: Certificate | None = None
    integrity_failures: list | None = None

    @cached_property
    def result(self):
        """The run's analysis result when the run is done, else None."""
        run = self.run
        return getattr(run, "result", None) if run.status == Status.DONE else None


@dataclass(frozen=True)
class Check:
    """A named check: ``fn(subject)`` returns the conditions it decides (often one)."""

    name: str
    fn: Callable[[Subject], Iterable[Condition]]

    def __call__(self, subject: Subject) -> list[Condition]:
        return list(self.fn(subject))


def _fmt_date(d) -> str:
    return d.isoformat() if d else "—"


def run_profile_id(run: BenchRun):
    """The profile the bench ran: the run's own, else its program's."""
    if run.profile_id:
        return run.profile_id
    return cast("BenchProgram", run.program).profile_id if run.program_id else None


def result_band_for(result, tolerance: Tolerance) -> dict | None:
    """The analysed band of ``result`` that matches the tolerance's band, or None.

    The band must have been asked for when the run was analysed (``params['band']``);
    edges match within :data:`BAND_EDGE_RTOL`, an open upper edge matches the Nyquist
    frequency.
    """
    band = ResultSummary.of(result).band
    if not band or tolerance.band_lo_hz is None:
        return None
    f1, f2 = band.get("f1_hz"), band.get("f2_hz")
    if f1 is None or f2 is None:
        return None
    hi = tolerance.band_hi_hz if tolerance.band_hi_hz is not None else result.fs_hz / 2.0
    if not (
        math.isclose(f1, tolerance.band_lo_hz, rel_tol=BAND_EDGE_RTOL, abs_tol=1e-9)
        and math.isclose(f2, hi, rel_tol=BAND_EDGE_RTOL)
    ):
        return None
    return band


# ---- the run -------------------------------------------------------------------------------


def _done(s: Subject) -> list[Condition]:
    """The run is done and has its analysis result."""
    if s.run.status != Status.DONE:
        return [
            Condition(
                "done", False, _("The run is %(s)s, not done.") % {"s": s.run.get_status_display()}
            )
        ]
    if s.result is None:
        return [Condition("done", False, _("The run has no analysis result."))]
    return [Condition("done", True, _("The analysis is done."))]


def _calibration(s: Subject) -> list[Condition]:
    """The bench was in calibration on the test date."""
    bench = s.run.bench
    test_date = timezone.localdate(s.run.tested_at)
    if bench.in_calibration(test_date):
        return [
            Condition(
                "calibration",
                True,
                _("Bench %(b)s was in calibration on %(d)s (due %(due)s).")
                % {"b": bench.code, "d": test_date, "due": _fmt_date(bench.calibration_due)},
            )
        ]
    return [
        Condition(
            "calibration",
            False,
            _(
                "Bench %(b)s was not in calibration on the test date %(d)s (calibrated "
                "%(on)s, due %(due)s)."
            )
            % {
                "b": bench.code,
                "d": test_date,
                "on": _fmt_date(bench.calibrated_on),
                "due": _fmt_date(bench.calibration_due),
            },
        )
    ]


def _motion(s: Subject) -> list[Condition]:
    """The motion the bench achieved matched its program within the tolerance bands."""
    if s.run.motion_valid is True:
        return [
            Condition(
                "motion",
                True,
                _("The bench motion matched its program within the program's tolerance bands."),
            )
        ]
    if s.run.motion_valid is False:
        detail = (s.result.motion_check or {}).get("message", "") if s.result else ""
        detail = motion_check_text(detail)  # the analysis's English verdict, worded
        return [
            Condition(
                "motion",
                False,
                _(
                    "The motion the bench achieved did not match its program within "
                    "the program's tolerance bands. %(m)s"
                )
                % {"m": detail},
            )
        ]
    return [
        Condition(
            "motion", False, _("The bench motion was not checked against a program or profile.")
        )
    ]


def _env_label(name: str) -> str:
    return {
        "temperature": _("ambient temperature"),
        "humidity": _("relative humidity"),
        "supply_voltage": _("supply voltage"),
    }[name]


def _env_problem(i) -> str:
    lim = {
        "lo": "—" if i.low is None else f"{i.low:g}",
        "hi": "—" if i.high is None else f"{i.high:g}",
        "u": i.unit,
        "q": _env_label(i.name),
    }
    if i.status == "missing":
        return _("the %(q)s was not recorded (limits %(lo)s … %(hi)s %(u)s)") % lim
    return _("the %(q)s was %(v)g %(u)s, outside %(lo)s … %(hi)s %(u)s") % {**lim, "v": i.value}


def _environment(s: Subject) -> list[Condition]:
    """The run was made within its device model's environmental limits (§6.3.3)."""
    check = environment_check(s.run)
    if check.ok and not check.limited:
        return [Condition("environment", True, _("The device model sets no environmental limits."))]
    if check.ok:
        return [
            Condition(
                "environment",
                True,
                _("The environmental conditions were within the device model's limits."),
            )
        ]
    parts = [_env_problem(i) for i in check.problems]
    return [
        Condition(
            "environment",
            False,
            _("The run was outside the device model's environmental conditions: %(p)s.")
            % {"p": "; ".join(parts)},
        )
    ]


# ---- the result ----------------------------------------------------------------------------


def _lowest_edge(result, tolerance: Tolerance | None) -> float | None:
    """The lowest frequency that must be resolved: the motion band's lower edge, and the
    tolerance band's lower edge when a band limit applies (None: the band starts at 0 Hz)."""
    # an analysed result holds its motion band [lo, hi] in its summary or (older) its params
    mb = cast(
        "list[float]",
        ResultSummary.of(result).motion_band_hz or (result.params or {}).get("motion_band_hz"),
    )
    edges = [float(mb[0])]
    if tolerance is not None and tolerance.band_sigma_limit_deg and tolerance.band_lo_hz:
        edges.append(float(tolerance.band_lo_hz))
    edges = [e for e in edges if e > 0]
    return min(edges) if edges else None


def _record_length(s: Subject) -> list[Condition]:
    """The record is long enough for the resolution the band assessed needs."""
    result = s.result
    if result is None:
        return []
    summary, params = ResultSummary.of(result), result.params or {}
    b = summary.setting("resolution_hz", params)
    if b is None or not (summary.motion_band_hz or params.get("motion_band_hz")):
        return [
            Condition(
                "record_length",
                False,
                _("The result does not state its resolution and motion band."),
            )
        ]
    f_low = _lowest_edge(result, s.tolerance)
    duration = float(result.duration_s)
    if f_low is None:
        return [
            Condition(
                "record_length", True, _("The band starts at 0 Hz; no resolution limit applies.")
            )
        ]
    if b <= f_low:
        return [
            Condition(
                "record_length",
                True,
                _("Record of %(t).0f s: resolution %(b).3g Hz resolves the band from %(f).3g Hz.")
                % {"t": duration, "b": b, "f": f_low},
            )
        ]
    return [
        Condition(
            "record_length",
            False,
            _(
                "Record of %(t).0f s gives a resolution of %(b).3g Hz, coarser than %(f).3g Hz "
                "(the lower edge of the band assessed): record about %(need).0f s or more at the "
                "same maximum-lag fraction, or re-analyse with a longer maximum lag."
            )
            % {"t": duration, "b": b, "f": f_low, "need": math.ceil(duration * b / f_low)},
        )
    ]


def _uncertainty(s: Subject) -> list[Condition]:
    """σ has a finite 95 % interval (and its degrees of freedom)."""
    result = s.result
    if result is None:
        return []
    lo, hi = result.sigma_ci_low_deg, result.sigma_ci_high_deg
    dof = ResultSummary.of(result).dof_sigma
    finite = all(v is not None and math.isfinite(v) for v in (lo, hi)) and dof
    return [
        Condition(
            "uncertainty",
            bool(finite),
            _("σ has a 95 %% interval [%(lo).3g, %(hi).3g]° (ν = %(n).0f).")
            % {"lo": lo, "hi": hi, "n": dof}
            if finite
            # xgettext:no-python-format
            else _("The result gives no finite 95 % interval of σ."),
        )
    ]


# ---- the tolerance -------------------------------------------------------------------------


def _tolerance_model(s: Subject) -> list[Condition]:
    """The tolerance is for the run's device model."""
    tol = s.tolerance
    if tol is None:
        return []
    same = tol.device_model_id == s.run.device.device_model_id
    return [
        Condition(
            "tolerance_model",
            same,
            _("Tolerance “%(t)s” is for this device model.") % {"t": tol.name}
            if same
            else _("Tolerance “%(t)s” is for another device model.") % {"t": tol.name},
        )
    ]


def _tolerance_profile(s: Subject) -> list[Condition]:
    """The tolerance is for the profile the bench ran."""
    if s.tolerance is None:
        return []
    same = s.tolerance.profile_id == run_profile_id(s.run)
    return [
        Condition(
            "tolerance_profile",
            same,
            _("The tolerance is for the profile the bench ran.")
            if same
            else _("The tolerance is for another sea-state profile than the run's."),
        )
    ]


def _tolerance_active(s: Subject) -> list[Condition]:
    """The tolerance is not retired."""
    if s.tolerance is None:
        return []
    active = s.tolerance.active
    return [
        Condition(
            "tolerance_active",
            active,
            _("The tolerance is active.") if active else _("The tolerance is retired."),
        )
    ]


def _rule_before_run(s: Subject) -> list[Condition]:
    """The tolerance and its decision rule were fixed before the run was recorded."""
    tol = s.tolerance
    if tol is None:
        return []
    fixed = tol.fixed_at <= s.run.created_at
    when = {
        "t": f"{timezone.localtime(tol.fixed_at):%Y-%m-%d %H:%M:%S}",
        "r": f"{timezone.localtime(s.run.created_at):%Y-%m-%d %H:%M:%S}",
    }
    return [
        Condition(
            "rule_before_run",
            fixed,
            _(
                "The tolerance and its decision rule were fixed on %(t)s, before the run was "
                "recorded (%(r)s)."
            )
            % when
            if fixed
            else _(
                "The tolerance was created or changed on %(t)s, after the run was recorded "
                "(%(r)s): the decision rule must be chosen before the run."
            )
            % when,
        )
    ]


def _band(s: Subject) -> list[Condition]:
    """A band limit needs σ in that band in the result."""
    tol = s.tolerance
    if tol is None or tol.band_sigma_limit_deg is None or s.result is None:
        return []
    band = result_band_for(s.result, tol)
    hi = f"{tol.band_hi_hz:g}" if tol.band_hi_hz is not None else _("the Nyquist frequency")
    ok = band is not None and band.get("ci95_deg") and None not in band["ci95_deg"]
    edges = {"lo": tol.band_lo_hz, "hi": hi}
    return [
        Condition(
            "band",
            bool(ok),
            _("σ in the band %(lo)g Hz – %(hi)s is in the result.") % edges
            if ok
            else _(
                "The tolerance limits σ in the band %(lo)g Hz – %(hi)s, but the run was "
                "not analysed in that band: re-analyse it with that band."
            )
            % edges,
        )
    ]


# ---- the evidence --------------------------------------------------------------------------


def _integrity(s: Subject) -> list[Condition]:
    """The result's content hash and the raw files' SHA-256, recomputed now (audited)."""
    failures = integrity.check_run(s.run) if s.integrity_failures is None else s.integrity_failures
    return [
        Condition(
            "integrity",
            not failures,
            _("The result and the raw files still match their SHA-256.")
            if not failures
            else " ".join(c.message() for c in failures),
        )
    ]


def _runs_text(runs) -> str:
    return ", ".join(f"#{r.pk} ({r.device.device_model} #{r.device.serial})" for r in runs)


def _shared_log(s: Subject) -> list[Condition]:
    """One log cannot be the error of two devices: a log attached to a run of another device
    blocks certification unless a QA lead recorded why (``SharedLogJustification``)."""
    shared = shared_log(run=s.run)
    if shared is None:
        return [Condition("shared_log", True, _("The run's log is attached to no other run."))]
    name = {"f": shared.name, "h": shared.raw_file.sha256[:12]}
    if not shared.other_devices:
        return [
            Condition(
                "shared_log",
                True,
                _(
                    "The same log (%(f)s, SHA-256 %(h)s…) is also run %(runs)s of "
                    "this device: a re-upload."
                )
                % {**name, "runs": ", ".join(f"#{r.pk}" for r in shared.same_device)},
            )
        ]
    runs = _runs_text(shared.other_devices)
    j = shared.justification
    if j is None:
        return [
            Condition(
                "shared_log",
                False,
                _(
                    "The same log (%(f)s, SHA-256 %(h)s…) is also attached to run "
                    "%(runs)s of another device: one record cannot certify two "
                    "devices. A QA lead must record why on the run page before this "
                    "run can be certified."
                )
                % {**name, "runs": runs},
            )
        ]
    return [
        Condition(
            "shared_log",
            True,
            _(
                "The same log (%(f)s, SHA-256 %(h)s…) is also attached to run "
                "%(runs)s; %(who)s recorded why on %(when)s: “%(reason)s”"
            )
            % {
                **name,
                "runs": runs,
                "who": j.recorded_by.get_full_name() or j.recorded_by.username,
                "when": f"{timezone.localtime(j.recorded_at):%Y-%m-%d %H:%M}",
                "reason": j.reason,
            },
        )
    ]


def _single_certificate(s: Subject) -> list[Condition]:
    """The run holds no other issued certificate or open draft (the draft signed aside)."""
    others = Certificate.objects.filter(
        run=s.run, state__in=[Certificate.State.ISSUED, Certificate.State.DRAFT]
    )
    if s.draft is not None:
        others = others.exclude(pk=s.draft.pk)
    clash = others.order_by("pk").first()
    if clash is None:
        return [
            Condition(
                "single_certificate",
                True,
                _("The run holds no other valid certificate or open draft."),
            )
        ]
    if clash.state == Certificate.State.ISSUED:
        return [
            Condition(
                "single_certificate",
                False,
                _("The run already holds certificate %(n)s: revoke it to issue a replacement.")
                % {"n": clash.number},
            )
        ]
    return [
        Condition(
            "single_certificate",
            False,
            _("The run already has an open draft (#%(pk)s): sign or discard it first.")
            % {"pk": clash.pk},
        )
    ]


#: The checks of this app, in the order they are evaluated and listed.
def reference_conditions(run) -> list:
    """The certification conditions of the run's frozen reference standards (code
    ``reference_standard``): each was in calibration on the test date, and none has since
    been found out of tolerance over a period that includes the run (reverse traceability:
    such a run is reviewed on the standard's impact page, not certified). No frozen
    reference (a bench without registered standards): no condition."""
    test_date = timezone.localdate(run.tested_at)
    out = []
    for link in (
        RunReference.objects.filter(run=run)
        .select_related("standard", "calibration")
        .order_by("standard__code")
    ):
        s = link.standard
        if not link.in_calibration:
            out.append(
                Condition(
                    "reference_standard",
                    False,
                    _(
                        "Reference standard %(s)s had no valid calibration certificate on the test "
                        "date %(d)s."
                    )
                    % {"s": s.code, "d": test_date},
                )
            )
            continue
        if s.out_of_tolerance_since is not None:
            good = last_good_calibration(s)
            start = good.calibrated_on if good is not None else None
            if start is None or test_date >= start:
                out.append(
                    Condition(
                        "reference_standard",
                        False,
                        _(
                            "Reference standard %(s)s was found out of tolerance since %(since)s; "
                            "this run lies in the affected period (review it on the standard's "
                            "impact page)."
                        )
                        % {"s": s.code, "since": s.out_of_tolerance_since},
                    )
                )
                continue
        # an in-calibration link is frozen with the certificate that covered the test date
        calibration = cast(StandardCalibration, link.calibration)
        out.append(
            Condition(
                "reference_standard",
                True,
                _("Reference standard %(s)s was in calibration on %(d)s (certificate %(c)s).")
                % {
                    "s": s.code,
                    "d": test_date,
                    "c": calibration.certificate_number or calibration.pk,
                },
            )
        )
    return out


def reference_standard_check(subject: Subject) -> list:
    """The certification check ``reference_standard`` (right after ``calibration`` in
    :data:`~dynerr_web.certification.conditions.CHECKS`): :func:`reference_conditions`."""
    return reference_conditions(subject.run)


CHECKS: tuple[Check, ...] = (
    Check("done", _done),
    Check("calibration", _calibration),
    Check("reference_standard", reference_standard_check),
    Check("motion", _motion),
    Check("environment", _environment),
    Check("record_length", _record_length),
    Check("uncertainty", _uncertainty),
    Check("tolerance_model", _tolerance_model),
    Check("tolerance_profile", _tolerance_profile),
    Check("tolerance_active", _tolerance_active),
    Check("rule_before_run", _rule_before_run),
    Check("band", _band),
    Check("integrity", _integrity),
    Check("shared_log", _shared_log),
    Check("single_certificate", _single_certificate),
)


def certification_conditions(
    *,
    run: BenchRun,
    tolerance: Tolerance | None = None,
    draft: Certificate | None = None,
    integrity_failures: list | None = None,
    skip: Iterable[str] = (),
) -> list[Condition]:
    """Which conditions for certifying ``run`` (against ``tolerance``) hold.

    Parameters
    ----------
    run : BenchRun
    tolerance : Tolerance, optional
        Without one, the tolerance checks (and the band) are left out.
    draft : Certificate, optional
        The draft being signed: it does not count as the run's other certificate.
    integrity_failures : list, optional
        :func:`dynerr_web.testing.benchruns.integrity.check_run` of the run, when already known.
    skip : iterable of str, optional
        Names of checks left out (``dynerr_web.certification.standing``: the checks of the
        certificate records, which do not decide whether the run passes).

    Returns
    -------
    list of Condition
        All of them, failing ones included, in the order of :func:`registered_checks`.
    """
    subject = Subject(
        run=run, tolerance=tolerance, draft=draft, integrity_failures=integrity_failures
    )
    skipped = frozenset(skip)
    return [cond for check in CHECKS if check.name not in skipped for cond in check(subject)]
