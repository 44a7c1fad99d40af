"""Validated query parameters of the list endpoints (API and HTML).

A list filter is a DRF serializer of optional fields; :func:`list_filters` validates the query
string against it and returns the selector's ``filters`` dict. A value that does not fit
(``?device=abc``, ``?tested_from=notadate``) is a 400 naming the parameter, never a 500 and
never silently dropped. drf-spectacular documents each field as a query parameter when the
serializer is given in ``extend_schema(parameters=[...])``.
"""

from __future__ import annotations

from rest_framework import serializers

__all__ = [
    "ListFilter",
    "bool_filter",
    "choice_filter",
    "date_filter",
    "id_filter",
    "list_filters",
    "text_filter",
]

# Primary keys are BigAutoField: a larger number can match nothing and overflows the database.
_MAX_ID = 2**63 - 1


def id_filter(what: str) -> serializers.IntegerField:
    """An optional primary key (a positive integer) of `what`."""
    return serializers.IntegerField(
        required=False, min_value=1, max_value=_MAX_ID, help_text=f"id of the {what}"
    )


def date_filter(what: str) -> serializers.DateField:
    """An optional ISO 8601 date (``YYYY-MM-DD``)."""
    return serializers.DateField(required=False, input_formats=["iso-8601"], help_text=what)


def choice_filter(choices, what: str) -> serializers.ChoiceField:
    """An optional value among `choices` (a Django ``TextChoices`` or a list of values)."""
    values = getattr(choices, "values", choices)
    return serializers.ChoiceField(required=False, choices=list(values), help_text=what)


def text_filter(what: str, *, max_length: int = 200) -> serializers.CharField:
    """An optional text (NUL characters refused, as in every DRF ``CharField``)."""
    return serializers.CharField(required=False, max_length=max_length, help_text=what)


def bool_filter(what: str) -> serializers.BooleanField:
    """An optional boolean (``true``/``false``/``1``/``0``)."""
    return serializers.BooleanField(required=False, allow_null=True, default=None, help_text=what)


class ListFilter(serializers.Serializer):
    """Base of the list filters; unknown parameters (``page``…) are not its business."""


def list_filters(filter_class: type[ListFilter], query_params) -> dict:
    """The validated, non-empty filters of `query_params` (a ``QueryDict`` or a dict).

    An empty value (``?device=``, as an HTML form sends it) means "no filter". Raises DRF's
    ``ValidationError`` (a 400 in the API) naming each bad parameter.
    """
    data = {
        k: v
        for k, v in query_params.items()
        if k in filter_class._declared_fields and v not in ("", None)
    }
    inp = filter_class(data=data)
    inp.is_valid(raise_exception=True)
    return {k: v for k, v in inp.validated_data.items() if v not in (None, "")}


def page_filters(request, filter_class: type[ListFilter]) -> dict:
    """The filters of an HTML list page: like :func:`list_filters`, but a bad value is dropped
    with a message saying so (the page shows the list without that filter), not a 400."""
    from django.contrib import messages
    from django.utils.translation import gettext as _
    from rest_framework.exceptions import ValidationError

    try:
        return list_filters(filter_class, request.GET)
    except ValidationError as exc:
        bad = exc.detail if isinstance(exc.detail, dict) else {}
    for name, errors in bad.items():
        messages.error(
            request,
            _("The filter “%(name)s=%(value)s” was not applied: %(reason)s")
            % {
                "name": name,
                "value": request.GET.get(name, "")[:60],
                "reason": " ".join(str(e) for e in errors),
            },
        )
    kept = request.GET.copy()
    for name in bad:
        kept.pop(name, None)
    return list_filters(filter_class, kept)
