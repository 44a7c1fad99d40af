"""Who reaches which page: a matrix of every HTML page against every role.

Allowed → 200, forbidden → 403, anonymous → redirect to the login page. Auditors and managers
read; only QA roles (operator, lead, admin) write, and a POST from a reader is refused with 403
and changes nothing. The expected sets come from the issue ("auditors read everything and
change nothing", "QA staff upload"), not from the views' own declarations.
"""

from __future__ import annotations

import pytest
from django.urls import reverse

from dynerr_web.core import roles
from dynerr_web.core.models import AuditEntry
from dynerr_web.lab.benches.models import Bench
from dynerr_web.lab.seastates.models import BenchProgram, SeaStateProfile
from dynerr_web.rawfiles.models import RawFile
from dynerr_web.registry.models import Device, DeviceModel, ProductionBatch
from dynerr_web.testing.benchruns.models import BenchRun, DeterministicSeries
from dynerr_web.testing.seatrials.models import SeaTrialReference

pytestmark = pytest.mark.django_db

ALL = set(roles.ALL_ROLES)
QA = {roles.QA_OPERATOR, roles.QA_LEAD, roles.ADMIN}
LEADS = {roles.QA_LEAD, roles.ADMIN}


def _pages(w) -> list[tuple[str, set[str]]]:
    """(url, roles that may GET it) for every page of the HTML interface."""
    raw = w.run.raw_files.first()
    return [
        (reverse("home"), ALL),
        (reverse("devices:device_list"), ALL),
        (reverse("devices:device_detail", args=[w.device.pk]), ALL),
        (reverse("devices:batch_list"), ALL),
        (reverse("devices:batch_detail", args=[w.batch.pk]), ALL),
        (reverse("benches:bench_list"), ALL),
        (reverse("benches:bench_detail", args=[w.bench.pk]), ALL),
        (reverse("seastates:profile_list"), ALL),
        (reverse("seastates:profile_detail", args=[w.profile.pk]), ALL),
        (reverse("seastates:program_list"), ALL),
        (reverse("seastates:program_detail", args=[w.program.pk]), ALL),
        (reverse("seastates:program_csv", args=[w.program.pk]), ALL),
        (reverse("benchruns:run_list"), ALL),
        (reverse("benchruns:run_detail", args=[w.run.pk]), ALL),
        (reverse("benchruns:run_status", args=[w.run.pk]), ALL),
        (reverse("benchruns:series_list"), ALL),
        (reverse("benchruns:series_detail", args=[w.series.pk]), ALL),
        (reverse("benchruns:series_status", args=[w.series.pk]), ALL),
        # Raw logs are evidence: QA and auditors (docs/ARCHITECTURE.md, API roles).
        (reverse("benchruns:raw_file_download", args=[raw.pk]), ALL - {roles.MANAGER}),
        (reverse("references:trial_list"), ALL),
        (reverse("references:trial_detail", args=[w.trial.pk]), ALL),
        (reverse("references:trial_status", args=[w.trial.pk]), ALL),
        # Forms that change something: QA only.
        (reverse("benchruns:run_new"), QA),
        (reverse("benchruns:series_new"), QA),
        (reverse("references:trial_new"), QA),
        (reverse("references:trial_derive", args=[w.trial.pk]), LEADS),
        (reverse("seastates:profile_new"), LEADS),
        (reverse("seastates:profile_new_parametric"), LEADS),
        (reverse("seastates:profile_new_table"), LEADS),
        (reverse("seastates:profile_new_record"), LEADS),
        (reverse("seastates:profile_new_version", args=[w.profile.pk]), LEADS),
        (reverse("seastates:profile_edit", args=[w.profile.pk]), LEADS),
        (reverse("seastates:program_new", args=[w.profile.pk]), LEADS),
        # The registry: QA leads create and edit; QA staff print a batch's labels.
        (reverse("devices:model_list"), ALL),
        (reverse("devices:device_new"), LEADS),
        (reverse("devices:device_edit", args=[w.device.pk]), LEADS),
        (reverse("devices:model_new"), LEADS),
        (reverse("devices:model_edit", args=[w.device.device_model_id]), LEADS),
        (reverse("devices:batch_new"), LEADS),
        (reverse("devices:batch_edit", args=[w.batch.pk]), LEADS),
        (reverse("devices:batch_import", args=[w.batch.pk]), LEADS),
        (reverse("devices:batch_labels", args=[w.batch.pk]), QA),
        (reverse("benches:bench_new"), LEADS),
        (reverse("benches:bench_edit", args=[w.bench.pk]), LEADS),
    ]


def _writes(w) -> list[str]:
    return [
        reverse("benchruns:run_new"),
        reverse("benchruns:run_preview"),
        reverse("benchruns:run_check"),
        reverse("benchruns:series_new"),
        reverse("references:trial_new"),
        reverse("references:trial_derive", args=[w.trial.pk]),
        reverse("seastates:profile_new_parametric"),
        reverse("seastates:profile_new_table"),
        reverse("seastates:profile_new_record"),
        reverse("seastates:profile_new_version", args=[w.profile.pk]),
        reverse("seastates:profile_edit", args=[w.profile.pk]),
        reverse("seastates:program_new", args=[w.profile.pk]),
        # Read-only pages refuse every POST too.
        reverse("benchruns:run_detail", args=[w.run.pk]),
        reverse("devices:device_list"),
        reverse("seastates:program_csv", args=[w.program.pk]),
        reverse("devices:device_new"),
        reverse("devices:device_edit", args=[w.device.pk]),
        reverse("devices:model_new"),
        reverse("devices:batch_new"),
        reverse("devices:batch_edit", args=[w.batch.pk]),
        reverse("devices:batch_import", args=[w.batch.pk]),
        reverse("benches:bench_new"),
        reverse("benches:bench_edit", args=[w.bench.pk]),
    ]


@pytest.mark.parametrize("role", roles.ALL_ROLES)
def test_each_role_reaches_exactly_its_pages(world, client, user_factory, role):
    client.force_login(user_factory(role=role))
    wrong = []
    for url, allowed in _pages(world):
        status = client.get(url).status_code
        expected = 200 if role in allowed else 403
        if status != expected:
            wrong.append((url, status, expected))
    assert wrong == [], f"{role}: (url, got, expected) {wrong}"


def test_anonymous_visitors_are_sent_to_the_login_page(world, client):
    for url, _allowed in _pages(world):
        resp = client.get(url)
        assert resp.status_code == 302, url
        assert resp["Location"].startswith(reverse("login") + "?next="), url


def test_a_user_without_a_role_is_refused_everywhere(world, client, user_factory):
    client.force_login(user_factory(role=None))
    for url, _allowed in _pages(world):
        assert client.get(url).status_code == 403, url


@pytest.mark.parametrize("role", [roles.AUDITOR, roles.MANAGER])
def test_readers_posts_are_refused_and_change_nothing(world, client, user_factory, role):
    client.force_login(user_factory(role=role))
    models = (
        BenchRun,
        DeterministicSeries,
        RawFile,
        SeaTrialReference,
        SeaStateProfile,
        BenchProgram,
        Device,
        DeviceModel,
        ProductionBatch,
        Bench,
    )
    before = {m: m.objects.count() for m in models}
    audit_before = AuditEntry.objects.count()
    for url in _writes(world):
        resp = client.post(url, {"name": "x", "seed": 1})
        assert resp.status_code == 403, url
    assert {m: m.objects.count() for m in models} == before
    assert AuditEntry.objects.count() == audit_before


@pytest.mark.parametrize("role", [roles.AUDITOR, roles.MANAGER])
def test_readers_see_no_write_buttons(world, client, user_factory, role):
    client.force_login(user_factory(role=role))
    pages = [
        reverse("home"),
        reverse("benchruns:run_list"),
        reverse("devices:device_detail", args=[world.device.pk]),
        reverse("seastates:profile_list"),
        reverse("seastates:profile_detail", args=[world.profile.pk]),
        reverse("seastates:program_detail", args=[world.program.pk]),
        reverse("references:trial_list"),
        reverse("references:trial_detail", args=[world.trial.pk]),
    ]
    write_links = [
        reverse("benchruns:run_new"),
        reverse("benchruns:series_new"),
        reverse("references:trial_new"),
        reverse("seastates:profile_new"),
        reverse("seastates:program_new", args=[world.profile.pk]),
        reverse("seastates:profile_new_version", args=[world.profile.pk]),
        reverse("references:trial_derive", args=[world.trial.pk]),
    ]
    for url in pages:
        html = client.get(url).content.decode()
        for link in write_links:
            assert f'href="{link}' not in html and f'action="{link}' not in html, (url, link)


def test_qa_sees_the_upload_buttons_and_only_leads_the_profile_ones(world, client, user_factory):
    derive = f'action="{reverse("references:trial_derive", args=[world.trial.pk])}"'
    new_profile = f'href="{reverse("seastates:profile_new")}"'
    trial = reverse("references:trial_detail", args=[world.trial.pk])
    client.force_login(world.qa)
    html = client.get(reverse("home")).content.decode()
    assert f'href="{reverse("benchruns:run_new")}"' in html
    assert new_profile not in html
    assert derive not in client.get(trial).content.decode()
    client.force_login(user_factory(role=roles.QA_LEAD))
    assert new_profile in client.get(reverse("home")).content.decode()
    assert derive in client.get(trial).content.decode()


def test_the_navigation_follows_the_role(world, client, user_factory):
    client.force_login(user_factory(role=roles.MANAGER))
    nav = client.get(reverse("home")).content.decode()
    assert f'href="{reverse("devices:batch_list")}"' in nav
    assert f'href="{reverse("seastates:program_list")}"' not in nav
    client.force_login(user_factory(role=roles.AUDITOR))
    nav = client.get(reverse("home")).content.decode()
    assert f'href="{reverse("seastates:program_list")}"' in nav
    assert f'href="{reverse("admin:index")}"' not in nav
