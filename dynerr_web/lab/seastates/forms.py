"""Forms of the sea-state profile and bench program pages (input only; the services check)."""

from __future__ import annotations

from typing import TYPE_CHECKING, cast

from django import forms
from django.utils.translation import gettext_lazy as _

from analysis.program import MOTION_ABORT_DB, MOTION_ALARM_DB
from dynerr_web.core.jobs import Status
from dynerr_web.core.relations import reverse_model
from dynerr_web.lab.benches.models import Axis, Bench

from .models import SeaStateProfile
from .services import ON_EXCEED

if TYPE_CHECKING:
    # for the type checker the mixin is what it always runs as: the front of a Form's MRO
    _FormBase = forms.Form
else:
    _FormBase = object

__all__ = [
    "ParametricProfileForm",
    "ProfileChangeForm",
    "ProfileFilterForm",
    "ProgramFilterForm",
    "ProgramForm",
    "RecordProfileForm",
    "TableProfileForm",
]

WAVE_MODELS = [("jonswap", _("JONSWAP")), ("pm", _("Pierson–Moskowitz"))]
SMOOTHING = [
    ("log", _("constant relative width (1/3 octave)")),
    ("fixed", _("constant width in Hz")),
    ("none", _("none: Welch's estimate as is")),
]


class _BandMixin(_FormBase):
    def clean(self):
        data = super().clean()
        assert data is not None  # Form.clean returns cleaned_data
        lo, hi = data.get("band_lo_hz"), data.get("band_hi_hz")
        if (lo is None) != (hi is None):
            self.add_error(
                "band_hi_hz",
                forms.ValidationError(
                    _("Give both ends of the band, or neither."), code="band_incomplete"
                ),
            )
        elif lo is not None and hi <= lo:
            self.add_error(
                "band_hi_hz",
                forms.ValidationError(
                    _("The band must end above where it starts."), code="band_order"
                ),
            )
        return data

    def band(self):
        d = self.cleaned_data
        if d.get("band_lo_hz") is None or d.get("band_hi_hz") is None:
            return None
        return (d["band_lo_hz"], d["band_hi_hz"])


class _ProfileBase(_BandMixin, forms.Form):
    name = forms.CharField(label=_("Name"), max_length=160)
    family = forms.SlugField(
        label=_("Profile family"),
        max_length=80,
        required=False,
        help_text=_("A short slug shared by the versions; default from the name."),
    )
    axis = forms.ChoiceField(label=_("Axis"), choices=Axis.choices)
    vessel = forms.CharField(label=_("Vessel"), max_length=160, required=False)
    displacement_t = forms.FloatField(label=_("Displacement, t"), required=False, min_value=0)
    band_lo_hz = forms.FloatField(label=_("Band from, Hz"), required=False, min_value=0)
    band_hi_hz = forms.FloatField(label=_("Band to, Hz"), required=False, min_value=0)

    def common(self) -> dict:
        d = self.cleaned_data
        return {
            "name": d["name"],
            "family": d.get("family") or "",
            "axis": d["axis"],
            "vessel": d.get("vessel") or "",
            "displacement_t": d.get("displacement_t"),
            "band": self.band(),
        }


class ParametricProfileForm(_ProfileBase):
    model = forms.ChoiceField(label=_("Wave spectrum"), choices=WAVE_MODELS, initial="jonswap")
    hs_m = forms.FloatField(label=_("Significant wave height Hs, m"), min_value=0.01)
    tp_s = forms.FloatField(label=_("Peak period Tp, s"), min_value=0.5)
    gamma = forms.FloatField(
        label=_("Peak enhancement γ (JONSWAP)"), initial=3.3, min_value=1, max_value=7
    )
    roll_period_s = forms.FloatField(
        label=_("Natural period of the hull, s"),
        min_value=0.5,
        help_text=_("The roll period for roll, the pitch period for pitch."),
    )
    damping = forms.FloatField(
        label=_("Damping ratio ζ"),
        min_value=0.001,
        max_value=2,
        help_text=_("Roll of small vessels: 0.05–0.2."),
    )
    slope_coefficient = forms.FloatField(
        label=_("Effective wave-slope coefficient"),
        initial=1.0,
        min_value=0.01,
        help_text=_("The fraction of the wave slope acting on the hull (1 for a small hull)."),
    )

    def params(self) -> dict:
        d = self.cleaned_data
        return {
            k: d[k]
            for k in (
                "model",
                "hs_m",
                "tp_s",
                "gamma",
                "roll_period_s",
                "damping",
                "slope_coefficient",
            )
        }


class TableProfileForm(_ProfileBase):
    uploaded = forms.FileField(
        label=_("Table file"),
        help_text=_(
            "Two columns: frequency, Hz and PSD of the angle, deg²/Hz (CSV; lines "
            "starting with # are skipped)."
        ),
    )


def _finished_trials():
    # The sea trials (testing, above) through their reverse relation.
    trials = reverse_model(SeaStateProfile, "sea_trials")
    return (
        trials.objects.filter(status=Status.DONE)
        .select_related("device_model")
        .order_by("-trial_date")
    )


class RecordProfileForm(_ProfileBase):
    uploaded = forms.FileField(
        label=_("Sea-trial record"),
        required=False,
        help_text=_("A log of the motion angle (CSV or NMEA): roll, pitch, or heading for yaw."),
    )
    sea_trial = forms.ModelChoiceField(
        label=_("or the reference channel of a sea trial"),
        required=False,
        queryset=_finished_trials(),
    )
    smoothing = forms.ChoiceField(
        label=_("Smoothing (the variance is kept)"), choices=SMOOTHING, initial="log"
    )

    def clean(self):
        data = super().clean()
        if not data.get("uploaded") and not data.get("sea_trial"):
            self.add_error(
                "uploaded",
                forms.ValidationError(
                    _("Upload a record or choose a sea trial."), code="record_or_trial_required"
                ),
            )
        return data


class ProfileChangeForm(_BandMixin, forms.Form):
    """A new version (or, while unused, an edit): name, vessel, band, parametric inputs."""

    name = forms.CharField(label=_("Name"), max_length=160)
    vessel = forms.CharField(label=_("Vessel"), max_length=160, required=False)
    displacement_t = forms.FloatField(label=_("Displacement, t"), required=False, min_value=0)
    band_lo_hz = forms.FloatField(label=_("Band from, Hz"), min_value=0)
    band_hi_hz = forms.FloatField(label=_("Band to, Hz"), min_value=0)
    hs_m = forms.FloatField(
        label=_("Significant wave height Hs, m"), min_value=0.01, required=False
    )
    tp_s = forms.FloatField(label=_("Peak period Tp, s"), min_value=0.5, required=False)
    gamma = forms.FloatField(
        label=_("Peak enhancement γ (JONSWAP)"), min_value=1, max_value=7, required=False
    )
    roll_period_s = forms.FloatField(
        label=_("Natural period of the hull, s"), min_value=0.5, required=False
    )
    damping = forms.FloatField(
        label=_("Damping ratio ζ"), min_value=0.001, max_value=2, required=False
    )
    slope_coefficient = forms.FloatField(
        label=_("Effective wave-slope coefficient"), min_value=0.01, required=False
    )

    PARAMETRIC = ("hs_m", "tp_s", "gamma", "roll_period_s", "damping", "slope_coefficient")

    def __init__(self, *args, profile: SeaStateProfile, **kwargs):
        self.profile = profile
        kwargs.setdefault("initial", self.initial_for(profile))
        super().__init__(*args, **kwargs)
        if profile.source != SeaStateProfile.Source.PARAMETRIC:
            for name in self.PARAMETRIC:
                del self.fields[name]

    @classmethod
    def initial_for(cls, profile: SeaStateProfile) -> dict:
        initial = {
            "name": profile.name,
            "vessel": profile.vessel,
            "displacement_t": profile.displacement_t,
            "band_lo_hz": profile.band_lo_hz,
            "band_hi_hz": profile.band_hi_hz,
        }
        for key in cls.PARAMETRIC:
            if key in (profile.params or {}):
                initial[key] = profile.params[key]
        return initial

    def changes(self) -> dict:
        """Only what differs from the profile, as the services' keyword arguments."""
        d = self.cleaned_data
        out: dict = {}
        for key in ("name", "vessel", "displacement_t"):
            if d.get(key) != getattr(self.profile, key):
                out[key] = (
                    d.get(key)
                    if d.get(key) is not None
                    else ("" if key != "displacement_t" else None)
                )
        if (d["band_lo_hz"], d["band_hi_hz"]) != (self.profile.band_lo_hz, self.profile.band_hi_hz):
            out["band"] = (d["band_lo_hz"], d["band_hi_hz"])
        for key in self.PARAMETRIC:
            if (
                key in self.fields
                and d.get(key) is not None
                and d[key] != (self.profile.params or {}).get(key)
            ):
                out[key] = d[key]
        return out


class ProgramForm(forms.Form):
    bench = forms.ModelChoiceField(label=_("Bench"), queryset=Bench.objects.order_by("code"))
    seed = forms.IntegerField(
        label=_("Seed"),
        min_value=0,
        initial=1,
        help_text=_("The phases are drawn from this seed: the same seed gives the same program."),
    )
    duration_s = forms.FloatField(
        label=_("Duration, s"),
        min_value=10,
        initial=900,
        help_text=_("Period of the motion; 15–20 minutes as in the paper."),
    )
    n_components = forms.IntegerField(
        label=_("Components"),
        min_value=2,
        required=False,
        help_text=_("About how many harmonics; default: every frequency the duration resolves."),
    )
    on_exceed = forms.ChoiceField(
        label=_("When a bench limit is exceeded"),
        choices=[
            (v, lbl)
            for v, lbl in (
                ("error", _("refuse (error)")),
                ("scale", _("scale the amplitudes down")),
            )
            if v in ON_EXCEED
        ],
        initial="error",
    )
    alarm_db = forms.FloatField(label=_("Alarm band, ±dB"), initial=MOTION_ALARM_DB, min_value=0.1)
    abort_db = forms.FloatField(label=_("Abort band, ±dB"), initial=MOTION_ABORT_DB, min_value=0.2)
    notes = forms.CharField(
        label=_("Notes"), required=False, widget=forms.Textarea(attrs={"rows": 2})
    )

    def __init__(self, *args, profile: SeaStateProfile | None = None, **kwargs):
        super().__init__(*args, **kwargs)
        if profile is not None:
            # Roll and pitch benches can share profiles; a yaw profile needs a yaw bench.
            axes = {"roll", "pitch"} if profile.axis in ("roll", "pitch") else {profile.axis}
            bench = cast(forms.ModelChoiceField, self.fields["bench"])
            bench.queryset = Bench.objects.filter(axis__in=axes).order_by("code")


class ProfileFilterForm(forms.Form):
    q = forms.CharField(
        label=_("Name"),
        required=False,
        widget=forms.TextInput(attrs={"type": "search", "size": 14}),
    )
    axis = forms.ChoiceField(
        label=_("Axis"), required=False, choices=[("", _("any")), *list(Axis.choices)]
    )
    source = forms.ChoiceField(
        label=_("Source"),
        required=False,
        choices=[("", _("any")), *list(SeaStateProfile.Source.choices)],
    )
    latest = forms.BooleanField(label=_("latest versions only"), required=False)


class ProgramFilterForm(forms.Form):
    profile = forms.ModelChoiceField(
        label=_("Profile"), required=False, queryset=SeaStateProfile.objects.all()
    )
    bench = forms.ModelChoiceField(
        label=_("Bench"), required=False, queryset=Bench.objects.order_by("code")
    )
