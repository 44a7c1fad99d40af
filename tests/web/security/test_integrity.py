"""What certificates rest on cannot change silently: raw files and analysis results refuse
QuerySet.update(), delete() and bulk paths, which would bypass save()/delete() (which refuse)
and the audit signals; the signing key is private from the moment it is written."""

from __future__ import annotations

import os
import stat

import pytest
from django.core.exceptions import ValidationError

from dynerr_web.certification.signing import ensure_signing_key
from dynerr_web.core.models import AuditEntry
from dynerr_web.rawfiles.models import RawFile
from dynerr_web.testing.benchruns.models import AnalysisResult
from tests.web.certification.factories import make_done_run


@pytest.fixture
def done(db):
    return make_done_run()


@pytest.mark.parametrize("model", [RawFile, AnalysisResult])
def test_a_bulk_update_of_an_immutable_record_is_refused(done, model):
    audit = AuditEntry.objects.count()
    field, value = ("original_name", "forged.csv") if model is RawFile else ("sigma_deg", 0.0)
    before = list(model.objects.values_list(field, flat=True))
    with pytest.raises(ValidationError, match="update"):
        model.objects.filter(pk__isnull=False).update(**{field: value})
    with pytest.raises(ValidationError, match="update"):
        rows = list(model.objects.all())
        for r in rows:
            setattr(r, field, value)
        model.objects.bulk_update(rows, [field])
    assert list(model.objects.values_list(field, flat=True)) == before
    assert AuditEntry.objects.count() == audit


def test_a_bulk_delete_of_analysis_results_is_refused(done):
    with pytest.raises(ValidationError, match="delete"):
        AnalysisResult.objects.all().delete()
    assert AnalysisResult.objects.filter(run=done).exists()


def test_a_bulk_delete_of_raw_files_is_refused(done):
    raw = done.raw_files.get()
    with pytest.raises(ValidationError, match="delete"):
        RawFile.objects.filter(pk=raw.pk).delete()
    assert RawFile.objects.filter(pk=raw.pk).exists()


def test_raw_files_cannot_be_bulk_created_without_an_audit_entry(done):
    raw = done.raw_files.get()
    copy = RawFile(
        original_name="x.csv", size=raw.size, sha256=raw.sha256, role=raw.role, file=raw.file.name
    )
    with pytest.raises(ValidationError, match="bulk_create"):
        RawFile.objects.bulk_create([copy])


def test_the_signing_key_file_is_never_readable_by_others(tmp_path, monkeypatch):
    # Written with the usual umask and no later chmod: the mode must come from creation.
    monkeypatch.setattr(os, "chmod", lambda *a, **k: None)
    old = os.umask(0o022)
    try:
        path = tmp_path / "signing" / "lab.p12"
        assert ensure_signing_key(path=path, password="demo", common_name="test lab")
        assert stat.S_IMODE(path.stat().st_mode) == 0o600
        assert ensure_signing_key(path=path, password="demo", force=True)
        assert stat.S_IMODE(path.stat().st_mode) == 0o600
        assert stat.S_IMODE(path.parent.stat().st_mode) & 0o077 == 0
    finally:
        os.umask(old)
    assert not path.with_suffix(".p12.tmp").exists()
