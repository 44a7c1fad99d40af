"""Reader refusals are worded by code in the user's language (issue 11 item 14): the Russian
interface shows no English sentence for the common ones, English keeps ``str(err)``."""

from __future__ import annotations

import gzip
import pickle
import re

import pytest
from django.conf import settings
from django.urls import reverse
from django.utils import translation

from analysis import readers
from analysis.errors import AnalysisError, GapError, LogFormatError, RecordTooShortError
from analysis.prepare import load_pair
from dynerr_web.core import roles
from dynerr_web.core.refusals import REFUSAL_CODES, refusal_text
from tests.web import factories as F

#: Three English words in a row: a sentence left untranslated (file and column names are
#: single tokens, so they do not match).
ENGLISH = re.compile(r"\b[A-Za-z]{2,}(?:\s+[A-Za-z]{2,}){2,}\b")


def _rows(ts) -> str:
    return "t,x,y\n" + "\n".join(f"{t:.3f},{t % 1:.3f},{t % 1:.3f}" for t in ts) + "\n"


def _write(tmp_path, name, content):
    p = tmp_path / name
    p.write_bytes(content if isinstance(content, bytes) else content.encode())
    return p


CASES = {
    # name: (code, build(tmp_path) → raises, expected line or None)
    "not a number": (
        "not_a_number",
        lambda d: readers.read_log(
            _write(
                d,
                "nan.csv",
                _rows([k / 10 for k in range(50)]).replace("\n2.000,0.000,", "\n2.000,abc,"),
            )
        ),
    ),
    "time backwards": (
        "time_backwards",
        lambda d: readers.read_log(
            _write(
                d, "back.csv", _rows([0, 0.1, 0.2, 0.15, 0.3] + [0.4 + k / 10 for k in range(40)])
            )
        ),
    ),
    "a hole": (
        "hole",
        lambda d: load_pair(
            _write(
                d,
                "hole.csv",
                _rows([k / 10 for k in range(600)] + [90 + k / 10 for k in range(600)]),
            )
        ),
    ),
    "too short": (
        "overlap_too_short",
        lambda d: load_pair(_write(d, "short.csv", _rows([k / 10 for k in range(20)]))),
    ),
    "no overlap": (
        "no_overlap",
        lambda d: load_pair(
            _write(d, "dev.csv", "t,y\n" + "\n".join(f"{k / 10},{k % 7}" for k in range(200))),
            bench=_write(
                d, "ref.csv", "t,x\n" + "\n".join(f"{100 + k / 10},{k % 7}" for k in range(200))
            ),
        ),
    ),
    "compressed": (
        "compressed",
        lambda d: readers.read_log(_write(d, "log.csv.gz", gzip.compress(b"t,x,y\n0,1,1\n"))),
    ),
    "binary": (
        "binary_file",
        lambda d: readers.read_log(_write(d, "photo.jpg", b"\xff\xd8\xff\xe0" + bytes(100))),
    ),
    "unknown columns": (
        "missing_channels",
        lambda d: load_pair(
            _write(d, "cols.csv", "t,a,b\n" + "\n".join(f"{k / 10},1,2" for k in range(100)))
        ),
    ),
    "empty": ("empty_file", lambda d: readers.read_log(_write(d, "empty.csv", ""))),
    "no data rows": ("no_data_rows", lambda d: readers.read_log(_write(d, "head.csv", "t,x,y\n"))),
}


def _refusal(tmp_path, build) -> AnalysisError:
    with pytest.raises(AnalysisError) as info:
        build(tmp_path)
    return info.value


@pytest.mark.parametrize("case", list(CASES))
def test_common_refusals_carry_a_code_and_read_russian_without_english(tmp_path, case):
    code, build = CASES[case]
    err = _refusal(tmp_path, build)
    assert err.code == code and code in REFUSAL_CODES
    with translation.override("en"):
        assert refusal_text(err) == str(err)  # English keeps the reader's own text
    with translation.override("ru"):
        text = refusal_text(err)
    assert re.search("[а-яё]", text), text
    assert not ENGLISH.search(text), text
    if isinstance(err, LogFormatError):
        assert text.startswith(f"{err.path.rsplit('/', 1)[-1]}")
        if err.line is not None:
            assert f"строка {err.line}" in text


def test_russian_numbers_in_a_refusal_use_the_decimal_comma(tmp_path):
    err = _refusal(tmp_path, CASES["a hole"][1])
    with translation.override("ru"):
        text = refusal_text(err)
    # Truth: the file jumps from t = 59.9 s to 90 s, a step of 30.1 s.
    assert "30,1 с" in text and "59,9 с" in text


def test_code_and_params_survive_pickling_and_leave_str_unchanged():
    err = LogFormatError(
        "/x/a.csv",
        3,
        "bad",
        "good",
        code="not_a_number",
        params={"column": "x", "value": "abc", "decimal": "."},
    )
    assert str(err) == "a.csv, line 3: bad (expected good)"
    back = pickle.loads(pickle.dumps(err))
    assert (back.code, back.params, str(back)) == (err.code, err.params, str(err))
    gap = pickle.loads(
        pickle.dumps(GapError("a.csv", 4, "hole", gap_s=2.0, code="hole", params={"gap_s": 2.0}))
    )
    assert (gap.code, gap.params, gap.gap_s) == ("hole", {"gap_s": 2.0}, 2.0)
    short = pickle.loads(
        pickle.dumps(RecordTooShortError("short", duration_s=1.0, code="record_too_short"))
    )
    assert (short.code, short.duration_s) == ("record_too_short", 1.0)
    assert AnalysisError("plain").code is None


def test_an_error_without_a_code_keeps_its_english_text():
    err = AnalysisError("something specific")
    with translation.override("ru"):
        assert refusal_text(err) == "something specific"


@pytest.fixture
def ru_qa_client(client):
    client.force_login(F.make_user(role=roles.QA_OPERATOR))
    client.cookies[settings.LANGUAGE_COOKIE_NAME] = "ru"
    return client


XHR = {"HTTP_X_REQUESTED_WITH": "XMLHttpRequest"}


@pytest.mark.django_db
@pytest.mark.parametrize(
    "name, content, code",
    [
        (
            "nan.csv",
            _rows([k / 10 for k in range(50)]).replace("\n2.000,0.000,", "\n2.000,abc,"),
            "not_a_number",
        ),
        ("photo.jpg", b"\xff\xd8\xff\xe0" + bytes(100), "binary_file"),
        (
            "back.csv",
            _rows([0, 0.1, 0.2, 0.15, 0.3] + [0.4 + k / 10 for k in range(40)]),
            "time_backwards",
        ),
    ],
)
def test_the_russian_preview_words_the_refusal_and_names_its_code(
    ru_qa_client, media_root, name, content, code
):
    data = content if isinstance(content, bytes) else content.encode()
    resp = ru_qa_client.post(
        reverse("benchruns:run_preview"), {"file": F.uploaded(name, data), "role": "log"}, **XHR
    )
    assert resp.status_code == 400
    body = resp.json()
    assert body["code"] == code
    assert name in body["error"] and re.search("[а-яё]", body["error"])
    assert not ENGLISH.search(body["error"]), body["error"]


@pytest.mark.django_db
def test_the_english_preview_keeps_the_readers_text(client, media_root):
    client.force_login(F.make_user(role=roles.QA_OPERATOR))
    content = _rows([k / 10 for k in range(50)]).replace("\n2.000,0.000,", "\n2.000,abc,")
    resp = client.post(
        reverse("benchruns:run_preview"),
        {"file": F.uploaded("nan.csv", content.encode()), "role": "log"},
        **XHR,
    )
    body = resp.json()
    assert body["code"] == "not_a_number"
    assert body["error"] == (
        "nan.csv, line 22: column 'x': 'abc' is not a number "
        "(expected a finite number with decimal '.')"
    )


@pytest.mark.django_db
def test_the_russian_preview_words_the_column_roles(ru_qa_client, media_root):
    content = "time_s,reference_deg,device_deg\n" + "".join(f"{k}.0,1.0,1.1\n" for k in range(40))
    resp = ru_qa_client.post(
        reverse("benchruns:run_preview"),
        {"file": F.uploaded("ok.csv", content.encode()), "role": "log"},
        **XHR,
    )
    assert resp.status_code == 200
    cols = resp.json()["preview"]["columns"]
    # The reader's names stay as data; the labels are the Russian wording.
    assert [c["role"] for c in cols] == ["time", "reference", "device"]
    assert [c["role_label"] for c in cols] == ["время", "эталон", "прибор"]
