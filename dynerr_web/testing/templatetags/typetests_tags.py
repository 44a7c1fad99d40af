"""Template filters of the type tests on other apps' pages (the certificate's section)."""

from __future__ import annotations

from django import template

from dynerr_web.testing.typetests.kinds import TestKind

register = template.Library()


@register.filter
def type_test_name(test: str) -> str:
    """``{{ t.test|type_test_name }}``: a stored test key's name in the active language."""
    try:
        return str(TestKind(test).label)
    except ValueError:
        return str(test)
