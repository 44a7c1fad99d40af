"""One read per upload: the request keeps the parsed record, the worker loads it, and the
result still reproduces from the raw bytes alone (dynerr_web.rawfiles.parsecache)."""

from __future__ import annotations

import hashlib
import io

import numpy as np
import pytest
from django.core.exceptions import ValidationError
from django.core.files.storage import default_storage

from analysis import readers
from dynerr_web.rawfiles import parsecache
from dynerr_web.testing.benchruns import services
from dynerr_web.testing.benchruns.models import Status
from tests.web import factories as F
from tests.web.conftest import media_files, parsed_caches

pytestmark = pytest.mark.django_db


@pytest.fixture
def program():
    return F.make_program()


@pytest.fixture
def sim(program):
    return F.simulated_run(program=program)


def _no_parsing(monkeypatch):
    calls = []

    def refuse(path, **kw):
        calls.append(path)
        raise AssertionError(f"the worker parsed {path} again")

    monkeypatch.setattr(readers, "read_log", refuse)
    return calls


def _counting(monkeypatch):
    calls, real = [], readers.read_log

    def count(path, **kw):
        calls.append(path)
        return real(path, **kw)

    monkeypatch.setattr(readers, "read_log", count)
    return calls


def test_an_upload_keeps_its_parsed_record_beside_the_raw_file(program, sim, media_root):
    run, _ = F.make_run(program=program, sim=sim)
    raw = run.raw_files.get()
    entry = raw.summary["parsed"]
    assert entry["name"].startswith(f"raw/{raw.sha256[:2]}/{raw.sha256}/parsed-")
    assert entry["key"] == parsecache.cache_key(raw.sha256, {"max_gap_s": None})
    with default_storage.open(entry["name"], "rb") as fh:
        assert hashlib.sha256(fh.read()).hexdigest() == entry["sha256"]
    assert len(parsed_caches(media_root)) == 1 and len(media_files(media_root)) == 1
    # truth: the reader run on the stored raw bytes
    fresh = readers.read_log(raw.file.path)
    cached = parsecache.load_record(raw, options={"max_gap_s": None}, path=raw.file.path)
    assert cached.path == raw.file.path and cached.source == fresh.source
    for name, ch in fresh.channels.items():
        np.testing.assert_array_equal(cached.channels[name].t, ch.t)
        np.testing.assert_array_equal(cached.channels[name].values, ch.values)
        np.testing.assert_array_equal(cached.channels[name].lines, ch.lines)


def test_the_worker_does_not_parse_a_cached_log_again(program, sim, media_root, monkeypatch):
    run, _ = F.make_run(program=program, sim=sim)
    calls = _no_parsing(monkeypatch)
    run = services.bench_run_analyse(run_id=run.pk)
    assert run.status == Status.DONE, run.error
    assert calls == []


@pytest.mark.parametrize("damage", ["delete", "tamper", "other_version"])
def test_without_a_trusted_cache_the_result_reproduces_from_the_raw_bytes(
    damage, program, sim, media_root, monkeypatch
):
    device = F.make_device()
    cached_run, _ = F.make_run(program=program, sim=sim, device=device)
    cached_run = services.bench_run_analyse(run_id=cached_run.pk)
    raw = cached_run.raw_files.get()
    entry = raw.summary["parsed"]
    if damage == "delete":
        default_storage.delete(entry["name"])
    elif damage == "tamper":
        with default_storage.open(entry["name"], "rb") as fh:
            body = bytearray(fh.read())
        body[len(body) // 2] ^= 0xFF
        default_storage.delete(entry["name"])
        default_storage.save(entry["name"], io.BytesIO(bytes(body)))
    else:
        monkeypatch.setattr(parsecache.analysis, "__version__", "9.9.9")
    # a second run of the same bytes shares the raw file (and its now untrusted cache)
    again, _ = F.make_run(program=program, sim=sim, device=device)
    assert again.raw_files.get().pk == raw.pk
    calls = _counting(monkeypatch)
    again = services.bench_run_analyse(run_id=again.pk)
    assert again.status == Status.DONE, again.error
    assert len(calls) == 1  # the raw file was parsed again
    # truth: the run analysed from the cache; the same bytes give the same result
    first, second = cached_run.result, again.result
    if damage == "other_version":
        assert second.sigma_deg == first.sigma_deg
    else:
        assert second.content_sha256 == first.content_sha256
        assert second.sigma_deg == first.sigma_deg


def test_a_run_with_other_reader_options_parses_the_raw_file(program, sim, media_root, monkeypatch):
    device = F.make_device()
    F.make_run(program=program, sim=sim, device=device)
    run, _ = F.make_run(program=program, sim=sim, device=device, params={"max_gap_s": 5.0})
    calls = _counting(monkeypatch)
    run = services.bench_run_analyse(run_id=run.pk)
    assert run.status == Status.DONE, run.error
    assert len(calls) == 1


def test_a_refused_upload_leaves_no_parsed_cache(program, media_root):
    bad = F.csv_bytes([[0.0, 1.0, 1.1], [0.05, 1.2, 1.3]]) + b"0.10,abc,1.4\n"
    with pytest.raises(ValidationError):
        services.bench_run_create(
            device=F.make_device(),
            bench=program.bench,
            operator=F.make_user(),
            log=F.uploaded("bad.csv", bad),
            program=program,
        )
    assert parsed_caches(media_root) == []


def test_one_log_parsed_under_two_names_writes_one_cache(tmp_path, media_root):
    # Two uploads of the same bytes race on one parsed cache (test_idempotency_race): the
    # cache must not depend on the request's file name or temporary path.
    text = "timestamp,x,y\n2024-05-01T10:00:00Z,1,2\n2024-05-01T10:00:00.5Z,3,4\n"
    sha = hashlib.sha256(text.encode()).hexdigest()
    records = []
    for name in ("bench-a.csv", "other-name.csv"):
        d = tmp_path / name.split(".")[0]
        d.mkdir()
        (d / name).write_text(text)
        records.append(readers.read_log(d / name))
    assert records[0].source != records[1].source
    created: list[str] = []
    first = parsecache.save_record(records[0], raw_sha256=sha, options={}, created=created)
    second = parsecache.save_record(records[1], raw_sha256=sha, options={}, created=created)
    assert first["sha256"] == second["sha256"]
    assert created == [first["name"]]  # written once, found equal the second time


def test_a_cached_record_names_the_runs_file_not_the_uploads(program, sim, media_root):
    run, _ = F.make_run(program=program, sim=sim)
    raw = run.raw_files.get()
    options = raw.summary["parsed"]["options"]
    record = parsecache.load_record(raw, options=options, path="/somewhere/run-7-bench.csv")
    assert record is not None
    assert record.path == "/somewhere/run-7-bench.csv"
    assert record.source == "run-7-bench.csv"
