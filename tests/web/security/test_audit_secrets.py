"""The append-only audit trail never holds a secret: auditors read it and nothing written
there can be taken back. An API token's key is its primary key and its str(), so the entries
about a token must name it another way."""

from __future__ import annotations

import hashlib
import json

import pytest
from django.urls import reverse
from rest_framework.authtoken.models import Token

from dynerr_web.core import roles
from dynerr_web.core.models import AuditEntry
from tests.web import factories as F

pytestmark = pytest.mark.django_db


def _trail_text() -> str:
    return json.dumps(
        list(AuditEntry.objects.values("object_pk", "object_repr", "changes", "reason")),
        default=str,
    )


def test_creating_and_deleting_an_api_token_leaves_its_key_out_of_the_trail():
    user = F.make_user(role=roles.QA_OPERATOR)
    token = Token.objects.create(user=user)
    key = token.key
    token.delete()
    entries = AuditEntry.objects.filter(model="authtoken.token")
    assert [e.action for e in entries.order_by("seq")] == ["create", "delete"]
    assert key not in _trail_text()
    # Still traceable: the entries name the token by the SHA-256 of its key, and its user.
    expected = "sha256:" + hashlib.sha256(key.encode()).hexdigest()[:16]
    assert {e.object_pk for e in entries} == {expected}
    assert all(str(user.pk) in e.object_repr for e in entries)


def test_an_auditor_reading_the_trail_sees_no_token_key(client):
    token = Token.objects.create(user=F.make_user(role=roles.QA_OPERATOR))
    client.force_login(F.make_user(role=roles.AUDITOR))
    page = client.get(reverse("certificates:audit")).content.decode()
    export = b"".join(
        client.get(reverse("certificates:audit_export", args=["json"])).streaming_content
    ).decode()
    api = client.get("/api/v1/audit-entries/?model=authtoken.token").content.decode()
    for text in (page, export, api):
        assert token.key not in text


def test_a_password_change_is_recorded_without_the_hash():
    user = F.make_user(role=roles.QA_OPERATOR)
    user.set_password("another-password-456")
    user.save()
    entry = AuditEntry.objects.filter(
        model="auth.user", object_pk=str(user.pk), action="update"
    ).latest("seq")
    assert entry.changes["password"] == ["<hidden>", "<changed>"]
    assert user.password not in _trail_text()
