"""The filter every statistics page, export and API endpoint shares.

One :class:`StatsFilter` turns into the ``Q`` objects the selectors use, so a page, its CSV and
its API answer count the same rows.
"""

from __future__ import annotations

import datetime as dt
from dataclasses import asdict, dataclass

from django import forms
from django.contrib.auth import get_user_model
from django.db.models import Exists, OuterRef, Q
from django.utils import timezone
from django.utils.translation import gettext_lazy as _

from dynerr_web.lab.benches.models import Bench
from dynerr_web.lab.seastates.models import SeaStateProfile
from dynerr_web.registry.models import DeviceModel, ProductionBatch
from dynerr_web.testing.benchruns.models import BenchRun

__all__ = ["StatsFilter", "StatsFilterForm"]


@dataclass(frozen=True)
class StatsFilter:
    """Which devices and runs a statistic covers.

    Attributes
    ----------
    device_model, batch : int or None
        Restrict the devices (ids).
    profile, bench, operator : int or None
        Restrict the runs (ids): sea-state profile, motion bench, operator (user).
    date_from, date_to : datetime.date or None
        Restrict the runs to those tested on these days, both inclusive, in ``TIME_ZONE``.
    """

    device_model: int | None = None
    batch: int | None = None
    profile: int | None = None
    bench: int | None = None
    operator: int | None = None
    date_from: dt.date | None = None
    date_to: dt.date | None = None

    @property
    def has_run_filters(self) -> bool:
        """True when the runs, not only the devices, are restricted."""
        return any(
            v is not None
            for v in (self.profile, self.bench, self.operator, self.date_from, self.date_to)
        )

    def device_q(self, prefix: str = "") -> Q:
        """``Q`` on Device fields; `prefix` is the path to the device (``"device__"``)."""
        q = Q()
        if self.device_model is not None:
            q &= Q(**{f"{prefix}device_model_id": self.device_model})
        if self.batch is not None:
            q &= Q(**{f"{prefix}batch_id": self.batch})
        return q

    def run_q(self, prefix: str = "") -> Q:
        """``Q`` on BenchRun fields only (no device fields); `prefix` is the path to the run."""
        q = Q()
        if self.profile is not None:
            q &= Q(**{f"{prefix}profile_id": self.profile})
        if self.bench is not None:
            q &= Q(**{f"{prefix}bench_id": self.bench})
        if self.operator is not None:
            q &= Q(**{f"{prefix}operator_id": self.operator})
        # Whole local days as an instant range, so the tested_at index serves the filter.
        if self.date_from is not None:
            q &= Q(**{f"{prefix}tested_at__gte": _day_start(self.date_from)})
        if self.date_to is not None:
            q &= Q(**{f"{prefix}tested_at__lt": _day_start(self.date_to + dt.timedelta(days=1))})
        return q

    def runs_q(self) -> Q:
        """``Q`` on BenchRun for both the device and the run restrictions."""
        return self.device_q("device__") & self.run_q()

    def as_query(self) -> dict[str, str]:
        """The filter as query-string parameters (what the form and the API read)."""
        return {
            k: v.isoformat() if isinstance(v, dt.date) else str(v)
            for k, v in asdict(self).items()
            if v is not None
        }

    def with_(self, **changes) -> StatsFilter:
        return StatsFilter(**{**asdict(self), **changes})


def _day_start(day: dt.date) -> dt.datetime:
    return timezone.make_aware(dt.datetime.combine(day, dt.time.min))


class StatsFilterForm(forms.Form):
    """The dashboard's filter bar (GET). ``to_filter()`` gives the :class:`StatsFilter`."""

    device_model = forms.ModelChoiceField(
        DeviceModel.objects.order_by("manufacturer", "name"),
        required=False,
        label=_("Device model"),
        empty_label=_("all models"),
    )
    profile = forms.ModelChoiceField(
        SeaStateProfile.objects.order_by("name", "-version"),
        required=False,
        label=_("Profile"),
        empty_label=_("all profiles"),
    )
    batch = forms.ModelChoiceField(
        ProductionBatch.objects.order_by("code"),
        required=False,
        label=_("Batch"),
        empty_label=_("all batches"),
    )
    bench = forms.ModelChoiceField(
        Bench.objects.order_by("code"),
        required=False,
        label=_("Bench"),
        empty_label=_("all benches"),
    )
    operator = forms.ModelChoiceField(
        get_user_model()
        .objects.filter(Exists(BenchRun.objects.filter(operator=OuterRef("pk"))))
        .order_by("username"),
        required=False,
        label=_("Operator"),
        empty_label=_("all operators"),
    )
    date_from = forms.DateField(
        required=False, label=_("Tested from"), widget=forms.DateInput(attrs={"type": "date"})
    )
    date_to = forms.DateField(
        required=False, label=_("Tested to"), widget=forms.DateInput(attrs={"type": "date"})
    )

    def clean(self):
        data = super().clean()
        assert data is not None  # Form.clean returns cleaned_data
        lo, hi = data.get("date_from"), data.get("date_to")
        if lo and hi and hi < lo:
            raise forms.ValidationError(
                _("The end date is before the start date."), code="empty_date_range"
            )
        return data

    def to_filter(self) -> StatsFilter:
        d = self.cleaned_data
        return StatsFilter(
            device_model=d["device_model"].pk if d.get("device_model") else None,
            batch=d["batch"].pk if d.get("batch") else None,
            profile=d["profile"].pk if d.get("profile") else None,
            bench=d["bench"].pk if d.get("bench") else None,
            operator=d["operator"].pk if d.get("operator") else None,
            date_from=d.get("date_from"),
            date_to=d.get("date_to"),
        )
