"""Data migration: each bench's free-text reference sensor and calibration dates become a
reference standard with one calibration certificate, and the existing runs are linked to it
(what the bench said at the time; in calibration as the run recorded it)."""

from django.db import migrations


def forwards(apps, schema_editor):
    Bench = apps.get_model("benches", "Bench")
    BenchRun = apps.get_model("benchruns", "BenchRun")
    Standard = apps.get_model("standards", "ReferenceStandard")
    Calibration = apps.get_model("standards", "StandardCalibration")
    RunReference = apps.get_model("standards", "RunReference")
    for bench in Bench.objects.order_by("pk"):
        code = f"{bench.code}-ref"[:60]
        if Standard.objects.filter(code=code).exists():
            continue
        standard = Standard.objects.create(
            code=code, name=(bench.reference_sensor or bench.code)[:200], serial="",
            kind="bench_reference", bench=bench, active=True)
        cal = Calibration.objects.create(
            standard=standard, certificate_number=bench.calibration_certificate or "",
            issuer="", calibrated_on=bench.calibrated_on, due_on=bench.calibration_due,
            uncertainty_deg=bench.ref_uncertainty_deg,
            uncertainty_k=bench.ref_uncertainty_k or 2.0)
        for run in BenchRun.objects.filter(bench=bench).only("pk", "tested_at",
                                                            "bench_in_calibration"):
            day = run.tested_at.date()
            covers = (cal.calibrated_on is None or cal.calibrated_on <= day) \
                and day <= cal.due_on
            RunReference.objects.create(run=run, standard=standard,
                                        calibration=cal if covers else None,
                                        in_calibration=bool(run.bench_in_calibration))


def backwards(apps, schema_editor):
    apps.get_model("standards", "RunReference").objects.all().delete()
    apps.get_model("standards", "StandardCalibration").objects.all().delete()
    apps.get_model("standards", "ReferenceStandard").objects.all().delete()


class Migration(migrations.Migration):
    dependencies = [
        ("standards", "0001_initial"),
        ("benches", "0002_bench_reference_data"),
        ("benchruns", "0003_heartbeat_shared_log_justification"),
    ]

    operations = [migrations.RunPython(forwards, backwards)]
