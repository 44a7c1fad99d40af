"""Read a type test's record(s) and run its :mod:`analysis.typetests` function.

Two steps, so the upload can tell them apart: :func:`read_records` reads the files with the
readers bench runs use (:func:`analysis.prepare.load_pair` for a pair,
:func:`analysis.readers.read_log` for one channel, :func:`analysis.typetests.read_output_log`
for an NMEA output) and raises their :class:`~analysis.errors.AnalysisError` for a file that
cannot be read (the upload is refused, nothing is kept); :func:`evaluate` runs the test and
raises :class:`~analysis.typetests.TypeTestError` when the record cannot be tested (the
upload is refused too, with that code). Both are small arithmetic on a few thousand samples:
the upload runs them in the request (about 0.1 s for the simulated records), not on a worker.

The result JSON (schema :data:`~.models.RESULT_SCHEMA`): ``test``, ``preset``, ``rule``,
``parts`` (each analysis result's ``to_dict()``: one per follow-up rate), ``checks`` (every
check, the lab's limits applied), ``verdict``, ``figure`` (:mod:`.figures`).
"""

from __future__ import annotations

from dataclasses import asdict, dataclass
from pathlib import Path
from typing import Any

import numpy as np

import analysis
from analysis.errors import AnalysisError
from analysis.typetests import (
    TypeTestError,
    band_peak_amplitude,
    card_settling,
    course_change,
    follow_up,
    friction_from_releases,
    output_check,
    read_output_log,
    settling,
    speed_correction,
    static_error,
    swirl,
)
from analysis.typetests import presets as tt_presets
from analysis.typetests._common import heading_error, judge, overall

from . import figures
from .kinds import kind_of
from .models import RESULT_SCHEMA

__all__ = ["Records", "evaluate", "read_records"]


@dataclass(frozen=True)
class Records:
    """What the test reads: a pair (``t``, ``x``, ``y``, ``fs``), one heading channel per file
    (``singles``: ``(t, h, fs)``) or an NMEA output log (``output``)."""

    kind: str
    t: np.ndarray | None = None
    x: np.ndarray | None = None
    y: np.ndarray | None = None
    fs: float | None = None
    singles: tuple[tuple[np.ndarray, np.ndarray, float], ...] = ()
    output: Any = None


def _single(path: Path) -> tuple[np.ndarray, np.ndarray, float]:
    """The device heading of one log on a uniform grid (the unwrapped heading resampled
    linearly when the log's steps differ by more than 1 %), its times and rate."""
    from analysis.readers import read_log

    rec = read_log(path)
    ch = rec.channels.get("device") or rec.channels.get("heading")
    if ch is None:
        if len(rec.channels) != 1:
            raise AnalysisError(
                f"{path.name}: no device or heading channel (found {', '.join(rec.channels)})"
            )
        ch = next(iter(rec.channels.values()))
    t = np.asarray(ch.t, dtype=float)
    v = np.asarray(ch.values, dtype=float)
    if t.size < 3:
        raise AnalysisError(f"{path.name}: {t.size} samples, at least 3 are needed")
    dt = np.diff(t)
    step = float(np.median(dt))
    if np.max(np.abs(dt - step)) <= 0.01 * step:
        return t - t[0], v, 1.0 / step
    grid = np.arange(t[0], t[-1] + 1e-9, step)
    h = np.mod(np.interp(grid, t, np.unwrap(v, period=360.0)), 360.0)
    return grid - t[0], h, 1.0 / step


def read_records(kind: str, paths: list[Path]) -> Records:
    """Read the uploaded files of a test of `kind`.

    Raises
    ------
    AnalysisError
        The reader's refusal (with its ``code``, file and line), or ``too_many_files``.
    """
    k = kind_of(kind)
    if not 1 <= len(paths) <= k.max_files:
        raise TypeTestError(
            f"this test takes 1 to {k.max_files} records, {len(paths)} were given",
            code="too_many_files",
            params={"max": k.max_files, "n": len(paths)},
        )
    if k.files == "pair":
        from analysis.prepare import load_pair

        pair = load_pair(paths[0], None, heading=True)
        return Records(kind, t=pair.t, x=pair.x, y=pair.y, fs=float(pair.fs))
    if k.files == "nmea":
        return Records(kind, output=read_output_log(paths[0]))
    return Records(kind, singles=tuple(_single(p) for p in paths))


def _opt(params: dict, key: str) -> float | None:
    v = params.get(key)
    return None if v is None or v == "" else float(v)


def _run(rec: Records, preset: str, rule: str, params: dict) -> list:
    kind = rec.kind
    kw: dict[str, Any] = {"preset": preset, "rule": rule}
    if kind == "follow_up":
        rates = [float(r) for r in params.get("rates_dps") or []]
        return [follow_up(rec.x, rec.y, rec.fs, rate_dps=r, **kw) for r in rates]  # type: ignore[arg-type]
    if kind == "course_change":
        return [course_change(rec.x, rec.y, rec.fs, **kw)]  # type: ignore[arg-type]
    if kind == "static":
        return [static_error(rec.x, rec.y, rec.fs, **kw)]  # type: ignore[arg-type]
    if kind == "dynamic":
        e = heading_error(rec.x, rec.y)
        return [band_peak_amplitude(e, rec.fs, latitude_deg=_opt(params, "latitude_deg"), **kw)]  # type: ignore[arg-type]
    if kind == "swirl":
        field = _opt(params, "field_ut")
        return [swirl(rec.x, rec.y, rec.fs, field_ut=field, **kw)]  # type: ignore[arg-type]
    if kind == "output":
        return [output_check(rec.output, power_cut_s=_opt(params, "power_cut_s"), **kw)]
    if kind == "settling":
        _t, h, fs = rec.singles[0]
        lat = _opt(params, "latitude_deg")
        return [
            settling(
                h,
                fs,
                latitude_deg=lat,  # type: ignore[arg-type]
                true_heading_deg=_opt(params, "true_heading_deg"),
                **kw,
            )
        ]
    if kind == "card_settling":
        fs = rec.singles[0][2]
        recs = [h for _t, h, _fs in rec.singles]
        return [card_settling(recs, fs, limit_s=_opt(params, "limit_s"), **kw)]
    if kind == "friction":
        fs = rec.singles[0][2]
        recs = [h for _t, h, _fs in rec.singles]
        return [friction_from_releases(recs, fs, field_ut=_opt(params, "field_ut"), **kw)]  # type: ignore[arg-type]
    if kind == "speed_error":
        return [
            speed_correction(
                rec.x,
                rec.y,
                speed_kn=_opt(params, "speed_kn"),  # type: ignore[arg-type]
                course_deg=_opt(params, "course_deg"),  # type: ignore[arg-type]
                latitude_deg=_opt(params, "latitude_deg"),  # type: ignore[arg-type]
                corrected=params.get("corrected") is not False,
                **kw,
            )
        ]
    raise KeyError(kind)


def _checks(part) -> list:
    if hasattr(part, "checks"):
        return list(part.checks)
    return [part.check]


def _with_lab_limit(check, overrides: dict, lab_clause: str):
    """The check decided against the lab's limit for its quantity, when the lab set one."""
    lim = overrides.get(check.name)
    if lim is None or lim == "":
        return check
    return judge(
        check.name,
        check.value,
        float(lim),
        unit=check.unit,
        U=check.U,
        rule=check.rule,
        sense=check.sense,
        source=lab_clause or check.source,
    )


def evaluate(
    rec: Records,
    *,
    preset: str,
    rule: str = "simple",
    params: dict | None = None,
    limit_overrides: dict | None = None,
    lab_clause: str = "",
) -> dict:
    """Run the test on `rec`: the result JSON (see the module's notes).

    Raises
    ------
    TypeTestError
        The test's refusal (``rate_not_reached``, ``not_settled``, ``too_few_headings``…).
    """
    params = dict(params or {})
    overrides = dict(limit_overrides or {})
    k = kind_of(rec.kind)
    for name in k.required:
        if params.get(name) in (None, "", []):
            raise TypeTestError(
                f"the plan item gives no {name}: the test needs it",
                code="parameter_required",
                params={"name": name},
            )
    parts = _run(rec, preset, rule, params)
    checks = [_with_lab_limit(c, overrides, lab_clause) for p in parts for c in _checks(p)]
    bands = [_rate_band(rec.kind, preset, p) for p in parts for _c in _checks(p)]
    part_dicts = [p.to_dict() for p in parts]
    out = {
        "schema": RESULT_SCHEMA,
        "analysis_version": analysis.__version__,
        "test": rec.kind,
        "preset": preset,
        "rule": rule,
        "parts": part_dicts,
        "checks": [_clean(asdict(c)) | band for c, band in zip(checks, bands, strict=True)],
        "verdict": overall(checks),
        "figure": figures.figure(rec, part_dicts, params),
    }
    return out


def _rate_band(kind: str, preset: str, part) -> dict:
    """``{"rate_dps", "rate_band_dps": [lo, hi]}`` of a check judged in a rate band (the
    follow-up's: the preset's limit whose band holds the plateau rate, as
    :func:`analysis.typetests.follow_up` chooses it), else ``{}``."""
    rate = getattr(part, "rate_dps", None)
    if kind != "follow_up" or rate is None:
        return {}
    for lim in tt_presets.limits(kind, preset).values():
        if lim.rate_band_dps is None:
            continue
        lo, hi = lim.rate_band_dps
        if lo <= rate <= hi * (1 + 1e-9):
            return {"rate_dps": float(rate), "rate_band_dps": [float(lo), float(hi)]}
    return {}


def _clean(d: dict) -> dict:
    return {k: (None if isinstance(v, float) and not np.isfinite(v) else v) for k, v in d.items()}
