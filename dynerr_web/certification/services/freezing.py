"""Every figure a certificate prints, frozen from the run into a CertificateFigures."""

from __future__ import annotations

from typing import cast

from django.conf import settings
from django.utils import timezone

from analysis.typetests import TypeTestError
from analysis.typetests import presets as tt_presets
from dynerr_web.certification import decision as rules
from dynerr_web.certification import figures as fig
from dynerr_web.certification import pdf as pdf_mod
from dynerr_web.certification.models import (
    Tolerance,
)
from dynerr_web.certification.selectors import result_band_for
from dynerr_web.registry.models import customer_of
from dynerr_web.testing.benchruns.environment import environment_check
from dynerr_web.testing.benchruns.live.models import LiveRun
from dynerr_web.testing.benchruns.models import AnalysisResult, BenchRun
from dynerr_web.testing.benchruns.selectors import deterministic_table_for
from dynerr_web.testing.benchruns.summary import ResultSummary
from dynerr_web.testing.seatrials.selectors import sea_trial_for
from dynerr_web.testing.typetests import selectors as tt_selectors

# ---- freezing the figures ------------------------------------------------------------------


def _iso(v):
    return v.isoformat() if v else None


def _person(user) -> str:
    if user is None:
        return ""
    return user.get_full_name() or user.get_username()


def _latency_text(summary: ResultSummary) -> str:
    lat = summary.latency or {}
    if lat.get("latency_s") is None:
        return ""
    return f"{lat['latency_s']:.4g} s, " + (
        "compensated" if lat.get("compensated") else "not compensated"
    )


def _customer_figures(device) -> fig.Customer | None:
    """The customer who ordered the test and the order number (§7.8.2.1 e), or None."""
    customer, order = customer_of(device)
    if customer is None:
        return (
            fig.Customer(name="", address="", contact="", order_reference=order) if order else None
        )
    contact = ", ".join(
        x for x in (customer.contact_name, customer.contact_email, customer.contact_phone) if x
    )
    return fig.Customer(
        id=customer.pk,
        name=customer.name,
        address=customer.address,
        contact=contact,
        order_reference=order,
    )


def _device_figures(device) -> fig.DeviceFigures:
    dm = device.device_model
    dtype = dm.device_type
    return fig.DeviceFigures(
        id=device.pk,
        type=dtype.name,
        kind=dtype.kind,
        quantity=dtype.quantity,
        manufacturer=dm.manufacturer,
        model=dm.name,
        serial=device.serial,
        firmware=device.firmware,
        batch=device.batch.code if device.batch else "",
        received_on=_iso(device.received_on),
    )


def _bench_figures(run: BenchRun) -> fig.BenchFigures:
    b = run.bench
    return fig.BenchFigures(
        code=b.code,
        name=b.name,
        axis=b.axis,
        reference_sensor=b.reference_sensor,
        calibration_certificate=b.calibration_certificate,
        calibrated_on=_iso(b.calibrated_on),
        calibration_due=_iso(b.calibration_due),
        in_calibration=b.in_calibration(timezone.localdate(run.tested_at)),
    )


def _profile_figures(profile) -> fig.ProfileFigures:
    return fig.ProfileFigures(
        id=profile.pk,
        name=profile.name,
        family=profile.family,
        version=profile.version,
        axis=profile.axis,
        source=profile.source,
        vessel=profile.vessel,
        band_hz=(profile.band_lo_hz, profile.band_hi_hz),
        sigma_deg=profile.sigma_deg,
    )


def _program_figures(program) -> fig.ProgramFigures | None:
    if program is None:
        return None
    return fig.ProgramFigures(
        code=program.code,
        seed=program.seed,
        duration_s=program.duration_s,
        n_components=program.n_components,
        scale=program.scale,
        alarm_db=program.alarm_db,
        abort_db=program.abort_db,
    )


def _method_figures(result: AnalysisResult) -> fig.MethodFigures:
    s = ResultSummary.of(result)
    params = result.params or {}
    band = s.motion_band_hz or params.get("motion_band_hz")
    return fig.MethodFigures(
        reference=pdf_mod.METHOD_REFERENCE,
        analysis_version=result.analysis_version,
        estimator=s.setting("method", params),
        window=s.setting("window", params),
        max_lag_s=s.setting("max_lag_s", params),
        nperseg=s.setting("nperseg", params),
        resolution_hz=s.setting("resolution_hz", params),
        dof=s.dof if s.stated("dof") else result.dof,
        dof_sigma=s.dof_sigma,
        motion_band_hz=None if band is None else tuple(band),
        detrend=params.get("detrend"),
        latency_text=_latency_text(s),
    )


def _result_figures(result: AnalysisResult, tolerance: Tolerance) -> fig.ResultFigures:
    s = ResultSummary.of(result)
    band = result_band_for(result, tolerance) if tolerance.band_sigma_limit_deg else s.band
    bands = s.bands or {}
    return fig.ResultFigures(
        sigma_deg=result.sigma_deg,
        sigma_time_deg=result.sigma_time_deg,
        mean_deg=result.mean_deg,
        rms_deg=result.rms_deg,
        sigma_ci95_deg=(result.sigma_ci_low_deg, result.sigma_ci_high_deg),
        n=result.n,
        fs_hz=result.fs_hz,
        duration_s=result.duration_s,
        bands=fig.freeze([bands[k] for k in ("drift", "motion", "noise") if k in bands]),
        band=fig.freeze(band),
        findings=fig.freeze(list(s.findings or [])),
        content_sha256=result.content_sha256,
        **_mean_interval(s),
    )


def _mean_interval(summary: ResultSummary) -> dict:
    """The mean's ``mean_u_deg``, ``mean_dof``, ``mean_ci95_deg`` when the result states them."""
    u, ci = summary.mean_u_deg, summary.mean_ci95_deg
    if u is None or not ci or None in ci:
        return {}
    nu = summary.mean_dof
    return {
        "mean_u_deg": float(u),
        "mean_dof": None if nu is None else float(nu),
        "mean_ci95_deg": (float(cast("float", ci[0])), float(cast("float", ci[1]))),
    }


def _motion_check_figures(mc: dict | None) -> fig.MotionCheck | None:
    if not mc:
        return None
    return fig.MotionCheck(
        valid=mc.get("valid"),
        status=mc.get("status"),
        message=mc.get("message"),
        total_level_db=mc.get("total_level_db"),
    )


def _deterministic_figures(device) -> fig.Deterministic | None:
    det = deterministic_table_for(device=device)
    if det is None or not det.table:
        return None
    t = fig.freeze(det.table)
    return fig.Deterministic(
        series_id=det.pk,
        tested_at=_iso(det.tested_at),
        amplitudes_deg=t.get("amplitudes_deg"),
        periods_s=t.get("periods_s"),
        rms_deg=t.get("rms_deg"),
        worst=t.get("worst"),
    )


def _sea_trial_figures(device_model, profile) -> tuple[fig.SeaTrial, ...]:
    trial = sea_trial_for(device_model=device_model, profile=profile)
    if trial is None or trial.sigma_deg is None:
        return ()
    return (
        fig.SeaTrial(
            id=trial.pk,
            name=trial.name,
            vessel=trial.vessel,
            date=_iso(trial.trial_date),
            reference_instrument=trial.reference_instrument,
            sigma_deg=trial.sigma_deg,
            mean_deg=trial.mean_deg,
        ),
    )


def _tolerance_figures(tolerance: Tolerance) -> fig.ToleranceFigures:
    return fig.ToleranceFigures(
        id=tolerance.pk,
        name=tolerance.name,
        preset=tolerance.preset,
        source_clause=tolerance.source_clause,
        limit_deg=tolerance.sigma_limit_deg,
        k=tolerance.sigma_factor,
        comparison_note=tolerance.comparison_note,
        mean_limit_deg=tolerance.mean_limit_deg,
        band_hz=None
        if tolerance.band_lo_hz is None
        else (tolerance.band_lo_hz, tolerance.band_hi_hz),
        band_limit_deg=tolerance.band_sigma_limit_deg,
        rule=tolerance.decision_rule,
        fixed_at=_iso(tolerance.fixed_at),
    )


def _freeze_figures(
    run: BenchRun, tolerance: Tolerance, result: AnalysisResult
) -> fig.CertificateFigures:
    """Every value the certificate prints (frozen into the draft as ``to_dict()``)."""
    device = run.device
    if run.profile is not None:
        profile = run.profile
    elif run.program is not None:
        profile = run.program.profile
    else:  # the bench-run services give every run a profile or a program
        raise ValueError(f"run {run.pk} names neither a profile nor a program")
    psd = (result.curves or {}).get("psd") or {}
    return fig.CertificateFigures(
        schema_version=fig.SCHEMA_VERSION,
        lab=fig.Lab(name=settings.LAB_NAME, address=settings.LAB_ADDRESS),
        device=_device_figures(device),
        run=fig.RunFigures(
            id=run.pk,
            tested_at=_iso(run.tested_at),
            created_at=_iso(run.created_at),
            operator=_person(run.operator),
            heading=run.heading,
            method=run.method,
        ),
        bench=_bench_figures(run),
        environment=fig.Environment.from_dict(
            environment_check(run, device.device_model).to_dict()
        ),
        customer=_customer_figures(device),
        profile=_profile_figures(profile),
        program=_program_figures(run.program),
        method=_method_figures(result),
        result=_result_figures(result, tolerance),
        uncertainty=fig.Uncertainty.from_dict(rules.freeze_budget(result)),
        motion_check=_motion_check_figures(result.motion_check),
        psd=fig.Psd(f_hz=tuple(psd.get("f") or ()), G=tuple(psd.get("G") or ())),
        deterministic=_deterministic_figures(device),
        sea_trials=_sea_trial_figures(device.device_model, profile),
        raw_files=tuple(
            # as the run names its files (its links): the bytes may be another run's too
            fig.RawFileFigures(
                id=link.raw_file_id,
                name=link.name,
                role=link.file_role,
                size=link.size,
                sha256=link.sha256,
            )
            for link in sorted(run.file_links.all(), key=lambda link: link.raw_file_id)
        ),
        tolerance=_tolerance_figures(tolerance),
        sequential=(seq := _sequential_figures(run)),
        type_tests=(tt := type_test_figures(device)),
        # the signing keys are added when the draft is signed; a run not streamed with a
        # tolerance stores no stopping rule; a device without type-test results no section
        absent=fig.SIGNING_KEYS
        | (frozenset({"sequential"}) if seq is None else frozenset())
        | (frozenset({"type_tests"}) if tt is None else frozenset()),
    )


def _preset_clause(test: str, preset: str) -> tuple[str, str, str, bool]:
    """``(standard, edition, clause, draft)`` of a preset's limits (clauses joined by ", ";
    draft: a limit was read from a draft)."""
    try:
        lims = list(tt_presets.limits(test, preset).values())
    except TypeTestError:  # a preset the analysis no longer holds
        return "", "", preset, False
    first = lims[0]
    clauses = ", ".join(dict.fromkeys(lim.clause for lim in lims))
    return first.standard, first.edition, clauses, any(lim.draft for lim in lims)


def _type_test_check(c: dict) -> fig.TypeTestCheck:
    return fig.TypeTestCheck(
        name=str(c.get("name", "")),
        value=c.get("value"),
        unit=str(c.get("unit") or ""),
        U=c.get("U"),
        limit=c.get("limit"),
        sense=str(c.get("sense") or "max"),
        rule=str(c.get("rule") or ""),
        verdict=str(c.get("verdict") or ""),
        source=str(c.get("source") or ""),
        band=str(c.get("band") or ""),
    )


def type_test_figures(device) -> fig.TypeTests | None:
    """The device's type tests as its record stands (None: no record, or no result yet):
    per planned test its clause, status and latest result with the raw files' SHA-256."""
    record = tt_selectors.record_of_device(device.pk)
    if record is None:
        return None
    rows = tt_selectors.record_rows(record)
    if not any(r.result is not None for r in rows):
        return None
    tests = []
    for r in rows:
        res = r.result
        standard, edition, clause, draft = _preset_clause(r.item.test, r.item.preset)
        links = sorted(res.file_links.all(), key=lambda x: x.raw_file_id) if res else []
        tests.append(
            fig.TypeTestFigures(
                position=r.item.position,
                test=r.item.test,
                preset=r.item.preset,
                standard=standard,
                edition=edition,
                clause=clause,
                draft=draft,
                status=r.status,
                rule=r.item.rule,
                lab_clause=r.item.lab_clause,
                result_id=res.pk if res else None,
                made_on=timezone.localdate(res.created_at).isoformat() if res else None,
                verdict=res.verdict if res else "",
                analysis_version=res.analysis_version if res else "",
                raw_files=tuple(
                    fig.RawFileFigures(
                        id=link.raw_file_id,
                        name=link.name,
                        role=link.file_role,
                        size=link.size,
                        sha256=link.sha256,
                    )
                    for link in links
                ),
                checks=tuple(_type_test_check(c) for c in r.checks),
            )
        )
    return fig.TypeTests(
        record_id=record.pk,
        plan=record.plan.name,
        verdict=tt_selectors.record_verdict(rows),
        tests=tuple(tests),
    )


def _sequential_figures(run: BenchRun) -> fig.SequentialStop | None:
    """The stopping rule of the live run this run was streamed as (None: uploaded, or
    streamed with no tolerance fixed at the start)."""
    live = LiveRun.objects.filter(run=run).select_related("stopped_by").first()
    if live is None or not live.decision:
        return None
    design = live.decision.get("design") or {}
    look = live.sequential or {}
    stopped_early = look.get("state") in ("pass", "fail")
    return fig.SequentialStop(
        name=design.get("name", ""),
        reference=design.get("reference", ""),
        alpha=design.get("alpha", 0.025),
        looks_s=tuple(design.get("looks_s") or ()),
        min_duration_s=design.get("min_duration_s", 0.0),
        min_dof=design.get("min_dof", 0.0),
        duration_s=live.decision.get("duration_s", 0.0),
        sigma_limit_deg=live.decision.get("sigma_limit_deg", 0.0),
        k=live.decision.get("k", 2.0),
        rule=live.decision.get("rule", ""),
        fingerprint=live.decision.get("fingerprint", ""),
        fixed_at=_iso(live.created_at),
        stop_s=look.get("t_s") if stopped_early else None,
        state=look.get("state", "") if stopped_early else "",
        alpha_spent=look.get("alpha_spent") if stopped_early else None,
        nominal_alpha=look.get("nominal_alpha") if stopped_early else None,
        stopped_by=_person(live.stopped_by) if live.stopped_by else "",
        stop_reason=live.stop_reason,
    )
