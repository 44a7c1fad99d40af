"""core.pages: the registry through which a higher app adds context to a lower app's page."""

from __future__ import annotations

import pytest

from dynerr_web.core import pages
from dynerr_web.core.relations import reverse_model
from dynerr_web.registry.models import Device


@pytest.fixture
def page(monkeypatch):
    monkeypatch.setattr(pages, "_PROVIDERS", {})
    return "tests.some_page"


def test_providers_merge_their_context_in_registration_order(page):
    pages.register_page_context(page, lambda *, obj: {"a": obj})
    pages.register_page_context(page, lambda *, obj: {"b": obj * 2})
    assert pages.page_context(page, obj=3) == {"a": 3, "b": 6}


def test_a_page_without_provider_gets_nothing(page):
    assert pages.page_context(page, obj=1) == {}


def test_registering_the_same_provider_twice_adds_it_once(page):
    def provider(*, obj):
        return {"a": obj}

    pages.register_page_context(page, provider)
    pages.register_page_context(page, provider)
    assert pages.page_context_providers(page) == (provider,)


def test_two_providers_giving_one_key_raise(page):
    pages.register_page_context(page, lambda *, obj: {"a": 1})
    pages.register_page_context(page, lambda *, obj: {"a": 2})
    with pytest.raises(KeyError, match="'a'"):
        pages.page_context(page, obj=None)


def test_the_certificates_app_fills_the_device_and_run_pages():
    from dynerr_web.certification import pages as cert_pages

    assert cert_pages.device_certificates_context in pages.page_context_providers(
        "devices.device_detail"
    )
    assert cert_pages.run_standing_context in pages.page_context_providers(
        "benchruns.run_detail.result"
    )


def test_reverse_model_names_the_higher_model_through_the_relation():
    from dynerr_web.certification.models import Certificate
    from dynerr_web.testing.benchruns.models import BenchRun

    assert reverse_model(Device, "bench_runs") is BenchRun
    assert reverse_model(BenchRun, "certificates") is Certificate
