"""The lab's own 403 and 404 pages, the skip link, and a demo server without DEBUG."""

from __future__ import annotations

import pytest
from django.core.management import call_command
from django.urls import reverse

from dynerr_web.core import roles
from tests.web import factories as F

pytestmark = pytest.mark.django_db


def test_a_forbidden_page_is_the_styled_403_naming_the_users_role(client):
    client.force_login(F.make_user(role=roles.MANAGER, first_name="Mark", last_name="Manager"))
    resp = client.get(reverse("benchruns:run_new"))
    html = resp.content.decode()
    assert resp.status_code == 403
    assert "Your role does not allow this page" in html
    assert "Mark Manager" in html and 'class="mainnav"' in html  # the app's frame, not bare text


def test_an_unknown_address_is_the_styled_404(client, settings):
    settings.DEBUG = False
    client.force_login(F.make_user(role=roles.AUDITOR))
    resp = client.get("/no-such-page/")
    assert resp.status_code == 404
    assert "There is no such page" in resp.content.decode()
    assert client.get(reverse("devices:device_detail", args=[999999])).status_code == 404


def test_every_page_starts_with_a_skip_link_to_the_content(client):
    client.force_login(F.make_user(role=roles.AUDITOR))
    html = client.get(reverse("home")).content.decode()
    assert html.index('class="skip-link" href="#main"') < html.index("<header")
    assert '<main id="main"' in html


class _Proc:
    pid = 1
    returncode = 0

    def poll(self):
        return 0

    def send_signal(self, sig):
        pass

    def wait(self, timeout=None):
        return 0


@pytest.mark.parametrize(
    ("argv", "env_debug", "expected"),
    [([], None, "false"), (["--debug"], None, "true"), ([], "true", "true")],
)
def test_runlocal_serves_without_debug_unless_asked(
    monkeypatch, settings, argv, env_debug, expected
):
    import subprocess

    from django.core.management.base import CommandError

    settings.CELERY_TASK_ALWAYS_EAGER = False
    if env_debug is None:
        monkeypatch.delenv("DEBUG", raising=False)
    else:
        monkeypatch.setenv("DEBUG", env_debug)
    seen = []
    monkeypatch.setattr(subprocess, "Popen", lambda cmd, env, cwd: seen.append(env) or _Proc())
    with pytest.raises(CommandError):  # the fake processes "stop" at once
        call_command("runlocal", *argv)
    assert {e["DEBUG"] for e in seen} == {expected}
