"""Uploads cannot exhaust the server: zip archives of a deterministic series are bounded in
member count, unpacked size and compression method; nested, encrypted and damaged archives are
refused with a message (never a 500); member names cannot leave the spool; and a request from
nobody signed in is refused above DYNERR_MAX_PUBLIC_REQUEST_MB before its body is read.
"""

from __future__ import annotations

import io
import zipfile

import pytest
from django.contrib.auth.models import AnonymousUser
from django.core.exceptions import ValidationError
from django.urls import reverse
from rest_framework.authtoken.models import Token

from dynerr_web.core import roles
from dynerr_web.core.middleware import RequestSizeLimitMiddleware
from dynerr_web.rawfiles.models import RawFile
from dynerr_web.rawfiles.uploads import Spool
from dynerr_web.testing.benchruns.models import DeterministicSeries
from tests.web import factories as F

MB = 1024 * 1024


def _zip(members: dict[str, bytes], *, method=zipfile.ZIP_DEFLATED) -> bytes:
    buf = io.BytesIO()
    with zipfile.ZipFile(buf, "w", compression=method) as z:
        for name, data in members.items():
            z.writestr(name, data)
    return buf.getvalue()


def _spool_zip(spool: Spool, data: bytes, name: str = "series.zip"):
    return spool.add_zip(spool.add(F.uploaded(name, data)))


def test_an_archive_with_more_members_than_allowed_is_refused_before_unpacking(settings):
    settings.DATA_UPLOAD_MAX_NUMBER_FILES = 5
    data = _zip({f"A{i}_T5.csv": b"t,x,y\n0,0,0\n" for i in range(1, 7)})
    with Spool() as spool, pytest.raises(ValidationError, match="6 files; at most 5"):
        _spool_zip(spool, data)


def test_a_bzip2_member_is_refused_because_it_unpacks_in_unbounded_memory():
    # zipfile feeds bzip2/LZMA a whole compressed chunk at once: 1 MB of bzip2 can expand to
    # gigabytes before the size check sees a byte. Only stored and deflate are bounded.
    data = _zip({"A5_T5.csv": b"0" * 10_000}, method=zipfile.ZIP_BZIP2)
    with Spool() as spool, pytest.raises(ValidationError, match=r"A5_T5\.csv is encrypted or"):
        _spool_zip(spool, data)


def test_a_zip_inside_the_zip_is_refused():
    inner = _zip({"A5_T5.csv": b"t,x,y\n"})
    with Spool() as spool, pytest.raises(ValidationError, match=r"inner\.zip is an archive"):
        _spool_zip(spool, _zip({"inner.zip": inner}))


def test_an_encrypted_member_is_refused_with_a_message():
    # zipfile cannot write encrypted members: set bit 0 ("encrypted") of the general-purpose
    # flags in the local header (offset 6) and the central directory entry (offset 8).
    data = bytearray(_zip({"A5_T5.csv": b"t,x,y\n0,0,0\n"}))
    data[6] |= 0x1
    data[data.index(b"PK\x01\x02") + 8] |= 0x1
    with Spool() as spool, pytest.raises(ValidationError, match="encrypted"):
        _spool_zip(spool, bytes(data))


def test_a_damaged_member_is_a_validation_error_not_a_crash():
    payload = bytes(range(256)) * 400
    data = bytearray(_zip({"A5_T5.csv": payload}))
    start = 30 + len("A5_T5.csv")  # local header (30 bytes) and the name, then the data
    for i in range(start + 50, start + 150):
        data[i] ^= 0xFF
    with Spool() as spool, pytest.raises(ValidationError, match="cannot be unpacked"):
        _spool_zip(spool, bytes(data))


def test_several_archives_together_cannot_unpack_beyond_the_request_limit(settings):
    # Each archive is within the per-file limit; together they would fill the disk.
    settings.DYNERR_MAX_UPLOAD_MB = 1
    settings.DYNERR_MAX_REQUEST_MB = 1
    data = _zip({"A5_T5.csv": b"0" * (MB * 6 // 10)})
    with Spool() as spool:
        _spool_zip(spool, data, "one.zip")
        with pytest.raises(ValidationError, match="unpack to more than 1 MB in all"):
            _spool_zip(spool, data, "two.zip")


def test_member_names_cannot_leave_the_spool_folder(tmp_path):
    data = _zip(
        {"../../../../tmp/evil.csv": b"1", "/etc/cron.d/x.csv": b"2", "dir\\..\\..\\win.csv": b"3"}
    )
    with Spool() as spool:
        out = _spool_zip(spool, data)
        root = spool._dir
        for sp in out:
            assert sp.path.resolve().is_relative_to(root.resolve())
            assert "/" not in sp.name and "\\" not in sp.name and ".." not in sp.name
    assert {sp.name for sp in out} == {"evil.csv", "x.csv", "win.csv"}


@pytest.mark.django_db
def test_a_refused_archive_answers_400_with_the_reason_and_stores_nothing(client):
    bench = F.make_bench()
    device = F.make_device()
    client.force_login(F.make_user(role=roles.QA_OPERATOR))
    data = _zip({"A5_T5.csv": b"0" * 1000}, method=zipfile.ZIP_BZIP2)
    resp = client.post(
        reverse("benchruns:series_new"),
        {
            "device": device.pk,
            "bench": bench.pk,
            "heading": "auto",
            "files": [F.uploaded("series.zip", data)],
        },
        headers={"x-requested-with": "XMLHttpRequest"},
    )
    assert resp.status_code == 400
    assert "A5_T5.csv" in str(resp.json()["errors"])
    assert DeterministicSeries.objects.count() == 0 and RawFile.objects.count() == 0


# ---- request size before the body is read --------------------------------------------------


def _request(rf, length: int, **extra):
    req = rf.post(
        "/verify/DE-2025-000001/", data=b"x", content_type="application/octet-stream", **extra
    )
    req.META["CONTENT_LENGTH"] = str(length)
    return req


@pytest.mark.django_db
def test_nobody_signed_in_may_send_a_body_over_the_public_limit(rf, settings):
    settings.DYNERR_MAX_REQUEST_MB = 300
    settings.DYNERR_MAX_PUBLIC_REQUEST_MB = 25
    mw = RequestSizeLimitMiddleware(lambda r: pytest.fail("the view must not run"))
    req = _request(rf, 26 * MB)
    req.user = AnonymousUser()
    resp = mw(req)
    assert resp.status_code == 413 and "25 MB" in resp.content.decode()


@pytest.mark.django_db
def test_a_bogus_api_token_does_not_lift_the_public_limit(rf, settings):
    settings.DYNERR_MAX_PUBLIC_REQUEST_MB = 25
    mw = RequestSizeLimitMiddleware(lambda r: pytest.fail("the view must not run"))
    req = _request(rf, 26 * MB, HTTP_AUTHORIZATION="Token " + "0" * 40)
    req.user = AnonymousUser()
    assert mw(req).status_code == 413


@pytest.mark.django_db
@pytest.mark.parametrize("how", ["session", "token"])
def test_a_signed_in_user_may_send_up_to_the_request_limit(rf, settings, how):
    settings.DYNERR_MAX_REQUEST_MB = 300
    settings.DYNERR_MAX_PUBLIC_REQUEST_MB = 25
    mw = RequestSizeLimitMiddleware(lambda r: "view")
    user = F.make_user(role=roles.QA_OPERATOR)
    if how == "token":
        req = _request(
            rf, 200 * MB, HTTP_AUTHORIZATION=f"Token {Token.objects.create(user=user).key}"
        )
        req.user = AnonymousUser()  # DRF authenticates tokens later, in the view
    else:
        req = _request(rf, 200 * MB)
        req.user = user
    assert mw(req) == "view"
    req.META["CONTENT_LENGTH"] = str(301 * MB)
    assert mw(req).status_code == 413


def test_the_size_check_runs_before_any_middleware_that_could_read_the_body(settings):
    # CsrfViewMiddleware parses a POST body in process_view; every __call__ runs before it,
    # but the check needs request.user, so it must come after AuthenticationMiddleware.
    mw = settings.MIDDLEWARE
    size = mw.index("dynerr_web.core.middleware.RequestSizeLimitMiddleware")
    assert size > mw.index("django.contrib.auth.middleware.AuthenticationMiddleware")
