"""Every ``ValidationError`` raised by the web app carries a stable ``code``.

The API returns the code next to the message (``{"errors": {field: [{"message", "code"}]}}``),
so a client can tell one refusal from another without parsing the wording. This guard parses
every module of :mod:`dynerr_web` (not the migrations) and lists each ``ValidationError(...)``
call that would reach a client without a code:

- a call with a ``code=`` keyword is coded;
- a Django ``ValidationError({field: ...})`` or ``ValidationError([...])`` ignores its own
  ``code=`` (each entry becomes its own error), so every entry must itself be a coded
  ``ValidationError(...)`` (checked where it stands) or ``refusal_error(...)`` (which always
  codes; see core/refusals.py);
- DRF's ``serializers.ValidationError`` applies its ``code=`` to every message of a dict, so
  it needs the keyword only;
- in a ``forms.py``, ``self.add_error(field, message)`` takes a coded
  ``forms.ValidationError(message, code=...)``, not a bare message (which has no code).
"""

from __future__ import annotations

import ast
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[3]
PACKAGE = ROOT / "dynerr_web"

#: Calls that build an already-coded ``ValidationError``.
CODED_BUILDERS = frozenset({"ValidationError", "refusal_error"})

#: Re-raises that keep the codes of the errors they carry, by the source of their argument.
ALLOWED_ARGUMENTS = frozenset(
    {
        "errors",  # a {field: ValidationError(..., code=...)} dict built just above the raise
        "exc.error_dict",  # re-raise of a caught error's per-field errors (codes kept)
        "exc.error_list",  # re-raise of a caught error's errors (codes kept)
    }
)


def _is_validation_error(func: ast.expr) -> bool:
    return (isinstance(func, ast.Name) and func.id == "ValidationError") or (
        isinstance(func, ast.Attribute) and func.attr == "ValidationError"
    )


def _drf_names(tree: ast.Module) -> set[str]:
    """Names under which the module reaches DRF's ValidationError."""
    names = set()
    for node in ast.walk(tree):
        if isinstance(node, ast.ImportFrom) and (node.module or "").startswith("rest_framework"):
            for alias in node.names:
                names.add(alias.asname or alias.name)
    return names


def _is_drf(func: ast.expr, drf: set[str]) -> bool:
    if isinstance(func, ast.Attribute):
        return isinstance(func.value, ast.Name) and func.value.id in drf
    return func.id in drf


def _coded_entry(node: ast.expr) -> bool:
    func = node.func if isinstance(node, ast.Call) else None
    name = func.attr if isinstance(func, ast.Attribute) else getattr(func, "id", None)
    return name in CODED_BUILDERS


def _problem(call: ast.Call, drf: set[str]) -> str | None:
    has_code = any(k.arg == "code" for k in call.keywords)
    first = call.args[0] if call.args else None
    if isinstance(first, ast.Dict | ast.List | ast.Tuple) and not _is_drf(call.func, drf):
        entries = first.values if isinstance(first, ast.Dict) else first.elts
        bare = [e for e in entries if not _coded_entry(e)]
        if bare:
            return "an entry is not a coded ValidationError(..., code=...)"
        return None
    if (
        isinstance(first, ast.Attribute)
        and first.attr in {"messages", "message_dict"}
        and not _is_drf(call.func, drf)
    ):
        return "re-raises the texts of an error: their codes are lost (pass its error_dict)"
    if has_code:
        return None
    if first is not None and ast.unparse(first) in ALLOWED_ARGUMENTS:
        return None
    return "no code="


def _is_bare_add_error(call: ast.Call) -> bool:
    if not (isinstance(call.func, ast.Attribute) and call.func.attr == "add_error"):
        return False
    error = call.args[1] if len(call.args) > 1 else None
    return error is not None and not _coded_entry(error)


def uncoded_validation_errors(package: Path = PACKAGE) -> list[str]:
    """``file:line: reason`` for each ValidationError(...) call of `package` without a code."""
    found = []
    for path in sorted(package.rglob("*.py")):
        if "migrations" in path.parts:
            continue
        tree = ast.parse(path.read_text(encoding="utf-8"), filename=str(path))
        drf = _drf_names(tree) | {"serializers", "exceptions"}
        for node in ast.walk(tree):
            if not isinstance(node, ast.Call):
                continue
            problem = None
            if _is_validation_error(node.func):
                problem = _problem(node, drf)
            elif path.name == "forms.py" and _is_bare_add_error(node):
                problem = "add_error with a bare message, not a coded ValidationError"
            if problem is not None:
                found.append(f"{path.relative_to(package.parent)}:{node.lineno}: {problem}")
    return found


def test_every_validation_error_has_a_code():
    missing = uncoded_validation_errors()
    assert not missing, "ValidationError without a code:\n" + "\n".join(missing)


@pytest.mark.parametrize(
    ("source", "ok"),
    [
        ('raise ValidationError(_("x"), code="x_refused")', True),
        ('raise ValidationError(_("x"))', False),
        ('raise forms.ValidationError(_("x"))', False),
        ('raise ValidationError({"f": ValidationError(_("x"), code="c")})', True),
        ('raise ValidationError({"f": _("x")}, code="c")', False),  # Django drops the outer code
        ('raise ValidationError({"f": refusal_error(err)})', True),
        ('raise ValidationError([ValidationError("a", code="a"), "b"])', False),
        ("raise ValidationError(errors)", True),
        ("raise ValidationError(exc.messages)", False),  # strings: the codes are lost
        ('raise ValidationError(exc.message_dict, code="c")', False),  # so are they here
        ("raise ValidationError(exc.error_dict)", True),
        (
            "from rest_framework import serializers\n"
            'raise serializers.ValidationError({"f": ["x"]}, code="c")',
            True,
        ),
        (
            "from rest_framework import serializers\n"
            'raise serializers.ValidationError({"f": ["x"]})',
            False,
        ),
        (
            "from rest_framework.exceptions import ValidationError\n"
            'raise ValidationError({"f": ["x"]}, code="c")',
            True,
        ),
    ],
)
def test_the_guard_tells_coded_from_uncoded(tmp_path, source, ok):
    package = tmp_path / "dynerr_web"
    package.mkdir()
    (package / "mod.py").write_text(source + "\n", encoding="utf-8")
    assert (uncoded_validation_errors(package) == []) is ok


@pytest.mark.parametrize(
    ("source", "ok"),
    [
        ('self.add_error("f", _("x"))', False),
        ('self.add_error("f", forms.ValidationError(_("x"), code="c"))', True),
        ('self.add_error("f", forms.ValidationError(_("x")))', False),
    ],
)
def test_a_form_adds_coded_errors(tmp_path, source, ok):
    package = tmp_path / "dynerr_web"
    (package / "app").mkdir(parents=True)
    (package / "app" / "forms.py").write_text(source + "\n", encoding="utf-8")
    assert (uncoded_validation_errors(package) == []) is ok
