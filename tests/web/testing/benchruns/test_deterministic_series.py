"""Deterministic series: harmonic logs (several files or one zip) → the amplitude × period table."""

from __future__ import annotations

import io
import tempfile
import zipfile
from pathlib import Path

import pytest
from django.core.exceptions import ValidationError

from analysis import simulate
from analysis.deterministic import harmonic_cell_from_name
from dynerr_web.rawfiles.models import RawFile
from dynerr_web.testing.benchruns import services
from dynerr_web.testing.benchruns.models import DeterministicSeries, HarmonicRun, Status
from dynerr_web.testing.benchruns.selectors import deterministic_table_for
from tests.web import factories as F
from tests.web.conftest import media_files

pytestmark = pytest.mark.django_db

CELLS = [(2.0, 5.0), (5.0, 3.0), (10.0, 7.0)]


def _harmonic(amp: float, per: float, name: str):
    device = simulate.make_device("inclinometer")
    sim = simulate.simulate_harmonic(
        device,
        amplitude_deg=amp,
        period_s=per,
        fs=20.0,
        duration_s=per * 8,
        seed=int(amp * 10 + per),
    )
    with tempfile.TemporaryDirectory() as tmp:
        data = simulate.write_csv(sim, Path(tmp) / name).read_bytes()
    return sim, data


@pytest.mark.parametrize(
    ("name", "cell"),
    [
        ("A5_T7.csv", (5.0, 7.0)),
        ("amp5_per7.csv", (5.0, 7.0)),
        ("run_a2.5_t10s.nmea", (2.5, 10.0)),
        ("ampl10-period3.txt", (10.0, 3.0)),
    ],
)
def test_it_reads_the_cell_from_the_file_name(name, cell):
    assert services.harmonic_cell_from_name(name) == cell


@pytest.mark.parametrize("name", ["amp2.5_per10s.csv", "ampl5_T7.csv", "run_T7_A5.csv"])
def test_it_reads_a_harmonic_name_as_the_cli_does(name):
    # Truth: the CLI's grammar, analysis.deterministic.harmonic_cell_from_name.
    assert services.harmonic_cell_from_name(name) == harmonic_cell_from_name(name)


def test_it_reads_the_cell_from_the_first_line_or_says_how_to_name_it():
    assert services.harmonic_cell_from_name("x.csv", "# amplitude_deg=2 period_s=10") == (2, 10)
    with pytest.raises(ValidationError, match=r"A5_T7\.csv"):
        services.harmonic_cell_from_name("bench_run.csv", "time_s,reference_deg,device_deg")


def test_a_series_is_tabulated_with_the_simulators_rms_error(django_capture_on_commit_callbacks):
    uploads, sims = [], {}
    for amp, per in CELLS:
        name = f"A{amp:g}_T{per:g}.csv"
        sim, data = _harmonic(amp, per, name)
        sims[(amp, per)] = sim
        uploads.append(F.uploaded(name, data))
    device = F.make_device()
    with django_capture_on_commit_callbacks(execute=True):
        series = services.deterministic_series_create(
            device=device, bench=F.make_bench(), operator=F.make_user(), files=uploads
        )
    series.refresh_from_db()
    assert series.status == Status.DONE, series.error
    for cell in HarmonicRun.objects.filter(series=series):
        sim = sims[(cell.amplitude_deg, cell.period_s)]
        # Reference: the simulator's exact RMS error of a sine through H(1/T) plus noise.
        assert cell.rms_error_deg == pytest.approx(sim.rms_analytic, rel=0.05)
    assert series.table["amplitudes_deg"] == [2.0, 5.0, 10.0]
    assert series.table["periods_s"] == [3.0, 5.0, 7.0]
    assert deterministic_table_for(device=device).pk == series.pk


def test_a_zip_of_harmonic_logs_is_one_series(django_capture_on_commit_callbacks):
    buf = io.BytesIO()
    with zipfile.ZipFile(buf, "w") as zf:
        for amp, per in CELLS[:2]:
            name = f"A{amp:g}_T{per:g}.csv"
            zf.writestr(f"series/{name}", _harmonic(amp, per, name)[1])
    with django_capture_on_commit_callbacks(execute=True):
        series = services.deterministic_series_create(
            device=F.make_device(),
            bench=F.make_bench(),
            operator=F.make_user(),
            files=[F.uploaded("grid.zip", buf.getvalue())],
        )
    assert series.runs.count() == 2
    series.refresh_from_db()
    assert series.status == Status.DONE


def test_a_bad_file_in_a_series_stores_nothing(media_root):
    good = F.uploaded("A2_T5.csv", _harmonic(2.0, 5.0, "A2_T5.csv")[1])
    bad = F.uploaded("A5_T5.csv", F.csv_bytes([[0, 0, 0]]) + b"0.05;x\n")
    with pytest.raises(ValidationError, match=r"A5_T5\.csv"):
        services.deterministic_series_create(
            device=F.make_device(), bench=F.make_bench(), operator=F.make_user(), files=[good, bad]
        )
    assert DeterministicSeries.objects.count() == 0 and RawFile.objects.count() == 0
    assert media_files(media_root) == []


def test_two_files_for_one_cell_are_refused():
    data = _harmonic(2.0, 5.0, "A2_T5.csv")[1]
    with pytest.raises(ValidationError, match="both the run"):
        services.deterministic_series_create(
            device=F.make_device(),
            bench=F.make_bench(),
            operator=F.make_user(),
            files=[F.uploaded("A2_T5.csv", data), F.uploaded("amp2_per5.csv", data)],
        )
