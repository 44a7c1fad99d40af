"""Forms of the type-test pages: a plan, a planned test's settings, an upload."""

from __future__ import annotations

from django import forms
from django.utils.translation import gettext_lazy as _

from analysis.typetests import presets as tt_presets

from .kinds import TestKind, kind_of, preset_choices
from .models import RULES, TypeTestPlanItem

__all__ = [
    "PARAM_FIELDS",
    "PlanCreateForm",
    "PlanItemAddForm",
    "PlanItemForm",
    "ResultUploadForm",
]

#: The form field of each plan-item parameter (kinds.Kind.params).
PARAM_FIELDS = {
    "rates_dps": lambda: forms.CharField(
        label=_("plateau rates, °/s"),
        help_text=_("comma-separated, e.g. 10, 20"),
        required=False,
    ),
    "latitude_deg": lambda: forms.FloatField(
        label=_("latitude of the test, °"), required=False, min_value=-89, max_value=89
    ),
    "true_heading_deg": lambda: forms.FloatField(
        label=_("true heading of the lubber line, °"), required=False
    ),
    "field_ut": lambda: forms.FloatField(
        label=_("horizontal field H, µT"), required=False, min_value=0.1
    ),
    "power_cut_s": lambda: forms.FloatField(
        label=_("power cut at, s on the log's time base"), required=False, min_value=0
    ),
    "limit_s": lambda: forms.FloatField(
        label=_("card settling limit, s"), required=False, min_value=0.1
    ),
    "speed_kn": lambda: forms.FloatField(
        label=_("speed of the run, kn"), required=False, min_value=0
    ),
    "course_deg": lambda: forms.FloatField(
        label=_("course of the run, ° true"), required=False, min_value=0, max_value=360
    ),
    "corrected": lambda: forms.BooleanField(
        label=_("the device corrects its output for speed itself"),
        help_text=_("unticked: the output is uncorrected and the formula is applied here"),
        required=False,
    ),
}


class PlanCreateForm(forms.Form):
    name = forms.CharField(label=_("Name of the plan"), max_length=160)
    note = forms.CharField(
        label=_("Note"), required=False, widget=forms.Textarea(attrs={"rows": 2})
    )


class PlanItemForm(forms.Form):
    """A planned test's preset, rule, parameters, the lab's limits and clause, the program.

    One "lab limit" field per quantity the current preset limits (empty: the preset's)."""

    preset = forms.ChoiceField(label=_("Preset (standard and clause)"))
    rule = forms.ChoiceField(label=_("Decision rule"), choices=RULES)
    lab_clause = forms.CharField(
        label=_("Lab clause"),
        required=False,
        max_length=300,
        help_text=_("the lab's own clause text; it names the lab limits below"),
    )
    program = forms.CharField(
        label=_("Bench program"), required=False, widget=forms.Textarea(attrs={"rows": 3})
    )

    def __init__(self, *args, item: TypeTestPlanItem, **kwargs):
        super().__init__(*args, **kwargs)
        self.item = item
        preset_field = self.fields["preset"]
        assert isinstance(preset_field, forms.ChoiceField)
        preset_field.choices = preset_choices(item.test)
        for name in kind_of(item.test).params:
            self.fields[f"param_{name}"] = PARAM_FIELDS[name]()
        self.quantities: list[str] = []
        for lim in tt_presets.limits(item.test, item.preset).values():
            if lim.quantity in self.quantities:
                continue
            self.quantities.append(lim.quantity)
            given = "—" if lim.value is None else f"{lim.value:g} {lim.unit}"
            self.fields[f"limit_{len(self.quantities) - 1}"] = forms.FloatField(
                label=_("Lab limit on %(q)s") % {"q": lim.quantity},
                help_text=_("preset: %(v)s (%(src)s)") % {"v": given, "src": lim.source()},
                required=False,
                min_value=0,
            )

    @classmethod
    def initial_of(cls, item: TypeTestPlanItem) -> dict:
        init: dict[str, object] = {
            "preset": item.preset,
            "rule": item.rule,
            "lab_clause": item.lab_clause,
            "program": item.program,
        }
        if "corrected" in kind_of(item.test).params:
            init["param_corrected"] = True  # the default: the device corrects itself
        for name, value in (item.params or {}).items():
            if name == "rates_dps" and isinstance(value, list):
                value = ", ".join(f"{v:g}" for v in value)
            init[f"param_{name}"] = value
        return init

    def clean_param_rates_dps(self):
        text = (self.cleaned_data.get("param_rates_dps") or "").replace(";", ",")
        try:
            return [float(v) for v in text.split(",") if v.strip()]
        except ValueError:
            raise forms.ValidationError(
                _("Give the rates as numbers separated by commas."), code="bad_rates"
            ) from None

    def params(self) -> dict:
        return {
            name: self.cleaned_data.get(f"param_{name}") for name in kind_of(self.item.test).params
        }

    def limit_overrides(self) -> dict:
        out = {}
        for i, q in enumerate(self.quantities):
            v = self.cleaned_data.get(f"limit_{i}")
            if v is not None:
                out[q] = v
        return out


class PlanItemAddForm(forms.Form):
    test = forms.ChoiceField(label=_("Test"), choices=TestKind.choices)


class ResultUploadForm(forms.Form):
    log = forms.FileField(label=_("Record"))
    log2 = forms.FileField(label=_("Second record (the other side)"), required=False)

    def __init__(self, *args, item: TypeTestPlanItem, **kwargs):
        super().__init__(*args, **kwargs)
        if kind_of(item.test).max_files < 2:
            del self.fields["log2"]
