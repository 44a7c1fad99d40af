"""Template helpers shared by every page."""


def test_audit_changes_read_as_field_old_to_new():
    from dynerr_web.core.templatetags.dynerr_ui import change_lines

    assert change_lines({"state": [None, "draft"], "event": "signed"}) == [
        "state: ∅ → draft",
        "event: signed",
    ]
    lines = change_lines({f"f{i}": [i, i + 1] for i in range(20)}, 5)
    assert len(lines) == 6 and "15" in lines[-1]


def test_stored_parameters_show_six_significant_figures():
    from dynerr_web.core.templatetags.dynerr_ui import param

    assert param(1.0000048077154218) == "1.00000"
    assert param("hann") == "hann" and param(None) == "—" and param(7) == 7


def test_a_mean_that_rounds_to_zero_prints_without_a_minus_sign():
    from dynerr_web.core.templatetags.dynerr_ui import fixed_like, sig

    # -0.00004 at the 4 decimals a σ of 0.260 supports is zero, not a negative reading.
    assert fixed_like(-0.00004, 0.260) == "0.0000"
    assert fixed_like(-0.00006, 0.260) == "-0.0001"  # a real negative keeps its sign
    assert sig(-0.0) == "0.00"
    assert sig(-0.000123) == "-0.000123"


def test_an_audit_change_of_a_choice_field_shows_its_label_in_the_page_language():
    # truth: the model field's own choices (ControlRules) and their Russian catalogue entries
    from django.utils import translation

    from dynerr_web.core.templatetags.dynerr_ui import change_lines
    from dynerr_web.registry.models import ControlRules

    changes = {"control_rules": [None, "western_electric"], "note": "western_electric"}
    with translation.override("ru"):
        lines = change_lines(changes, model="devices.devicemodel")
        label = str(ControlRules.WESTERN_ELECTRIC.label)
    assert lines[0].endswith(f"∅ → {label}") and "western_electric" not in lines[0]
    assert lines[1] == "note: western_electric"  # no field of the model: shown as stored
