"""Migrations benchruns 0007 / references 0005: the automatic many-to-many tables of a run's
and a sea trial's raw files become link rows carrying name and role; existing rows get the
names and roles the pages showed until now; tables, rows and stored hashes are untouched.
Runs on SQLite and, with ``DATABASE_URL``, on PostgreSQL."""

from __future__ import annotations

import datetime as dt

import pytest
from django.db import connection
from django.db.migrations.executor import MigrationExecutor

from dynerr_web.benchruns.models import BenchRunRawFile
from dynerr_web.rawfiles.models import RawFile
from dynerr_web.rawfiles.services import raw_file_store
from dynerr_web.references.models import SeaTrialRawFile, SeaTrialReference
from tests.web import factories as F

BEFORE = [
    ("benchruns", "0006_rawfile_moved_to_rawfiles_app"),
    ("references", "0004_raw_files_to_rawfiles_app"),
]


def _migrate(targets) -> None:
    executor = MigrationExecutor(connection)
    executor.loader.build_graph()
    executor.migrate(targets)


def _columns(table: str) -> set[str]:
    with connection.cursor() as cur:
        return {c.name for c in connection.introspection.get_table_description(cur, table)}


@pytest.mark.django_db(transaction=True)
def test_existing_links_get_the_names_and_roles_shown_until_now(media_root):
    run, _ = F.make_run()
    raw = run.raw_files.get()
    trial = SeaTrialReference.objects.create(
        name="trial",
        device_model=run.device.device_model,
        vessel="v",
        axis="roll",
        reference_instrument="FOG INS",
        trial_date=dt.date(2025, 5, 1),
    )
    ref_raw = raw_file_store(
        uploaded=F.uploaded("trial_ref.csv", b"t,roll\n0,1\n1,2\n"),
        role=RawFile.Role.REFERENCE_LOG,
        user=run.operator,
    )
    trial.raw_files.add(ref_raw)
    hashes = dict(RawFile.objects.values_list("pk", "sha256"))
    run_pairs = {(run.pk, raw.pk)}
    leaves = MigrationExecutor(connection).loader.graph.leaf_nodes()

    _migrate(BEFORE)
    assert "role" not in _columns("benchruns_benchrun_raw_files")
    with connection.cursor() as cur:
        cur.execute("SELECT benchrun_id, rawfile_id FROM benchruns_benchrun_raw_files")
        assert set(cur.fetchall()) == run_pairs  # the old table, its rows kept
    _migrate(leaves)

    assert {"role", "original_name", "uploaded_at", "uploaded_by_id"} <= _columns(
        "benchruns_benchrun_raw_files"
    )
    link = BenchRunRawFile.objects.select_related("raw_file").get(run=run)
    assert (link.raw_file_id, link.original_name, link.role) == (
        raw.pk,
        raw.original_name,
        raw.role,
    )
    assert link.uploaded_at == raw.uploaded_at and link.uploaded_by_id == raw.uploaded_by_id
    tlink = SeaTrialRawFile.objects.get(trial=trial)
    assert (tlink.original_name, tlink.role) == ("trial_ref.csv", "reference_log")
    # the raw-file rows and their hashes are untouched
    assert dict(RawFile.objects.values_list("pk", "sha256")) == hashes
