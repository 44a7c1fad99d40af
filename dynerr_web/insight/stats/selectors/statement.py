"""The one SQL statement over the counting runs that feeds every dashboard figure."""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any, NamedTuple

from django.db import connection
from django.db.models import (
    FloatField,
    Max,
    Min,
    QuerySet,
    Sum,
)
from django.db.models.fields.json import KeyTextTransform, KeyTransform
from django.db.models.functions import Cast

from dynerr_web.insight.stats.filters import StatsFilter
from dynerr_web.insight.stats.models import RunTally
from dynerr_web.testing.benchruns import summary as rsum
from dynerr_web.testing.benchruns.models import AnalysisResult

from .common import (
    _EDGE_NUDGE,
    BOX_BATCHES,
    CONTROL_POINTS,
    D4,
    E2,
    FAIL,
    FINDING_SHARE,
    NO_TOLERANCE,
    PASS,
)
from .runs import _COUNTING_COLUMNS, ToleranceMap, _counting_rows, _deciding_rows

# --------------------------------------------------------------------------------------------
# SQL over ORM queries
#
# The ORM builds every row-level query (filters, joins, tolerance, verdict, ranking); these
# helpers put its SQL, with its parameters kept apart, inside a WITH clause and aggregate it
# in plain SQL that PostgreSQL and SQLite both run. One statement then feeds several figures
# from a single pass over the runs. Nothing from a request is ever pasted into SQL text.


class _Statement:
    """SQL text and its parameters, assembled in the order they appear."""

    def __init__(self):
        self.parts: list[str] = []
        self.params: list = []

    def add(self, sql: str, *params) -> _Statement:
        self.parts.append(sql)
        self.params.extend(params)
        return self

    def add_query(self, qs: QuerySet) -> _Statement:
        sql, params = qs.query.sql_with_params()
        return self.add(sql, *params)

    def fetch(self) -> list[tuple]:
        with connection.cursor() as cur:
            cur.execute(" ".join(self.parts), tuple(self.params))
            return cur.fetchall()


def _compiled(model, expr) -> tuple[str, tuple]:
    """SQL of an ORM expression over `model`'s own table (columns named by the table)."""
    query = model.objects.all().query
    sql, params = query.get_compiler(connection=connection).compile(expr.resolve_expression(query))
    return sql, tuple(params)


def _band_fraction(band: str) -> tuple[str, tuple]:
    # the band's share of the variance in the result's summary (benchruns.summary: bands)
    return _compiled(
        AnalysisResult,
        Cast(
            KeyTextTransform("fraction", KeyTransform(band, KeyTransform(rsum.BANDS, rsum.FIELD))),
            FloatField(),
        ),
    )


def _verdict_sums() -> tuple[str, tuple]:
    """passed, failed, no tolerance, Σσ, Σσ², min σ, max σ of a group of counting rows."""
    return (
        "SUM(CASE WHEN verdict = %s THEN 1 ELSE 0 END),"
        " SUM(CASE WHEN verdict = %s THEN 1 ELSE 0 END),"
        " SUM(CASE WHEN verdict = %s THEN 1 ELSE 0 END),"
        " SUM(sigma), SUM(sigma * sigma), MIN(sigma), MAX(sigma)",
        (PASS, FAIL, NO_TOLERANCE),
    )


def _int(v) -> int:
    return 0 if v is None else int(v)


# --------------------------------------------------------------------------------------------
# the statement: every figure of the dashboard from one pass over the runs


#: Failure causes as small integers inside SQL (the statement's columns are numeric).
_CAUSES = ("mean", "drift", "noise", "motion", "unclassified")
#: Bin widths the histogram may take: 1, 2, 2.5 and 5 × 10^k degrees, 1e-6 … 5000°.
_WIDTHS = tuple(sorted(m * 10.0**k for k in range(-6, 4) for m in (1.0, 2.0, 2.5, 5.0)))


# The kinds of aggregated row the statement returns, one per query part (column names are the
# SELECT's, in its order; numbers come back as the database gives them: int, float, Decimal).


class _GroupSums(NamedTuple):
    """Deciding runs (part ``deciding``, ``key`` = batch) or every counting run (part
    ``bench``, ``key`` = bench) of one model, profile and key: count, verdicts, Σσ, Σσ²,
    min σ, max σ."""

    model: int
    profile_id: int | None
    key: int | None
    n: int
    passed: int
    failed: int
    no_tolerance: int
    s1: float
    s2: float
    lo: float
    hi: float


class _FailureRow(NamedTuple):
    """Failed deciding runs of one cause: their number, Σσ and the worst run."""

    cause: int
    run_id: int
    n: int
    s1: float
    sigma: float


class _PointRow(NamedTuple):
    """One of the last points of the focus group's I-MR chart, with the chart's centre lines
    and counts beyond the limits (over every point)."""

    seq: int
    run_id: int
    n: int
    beyond_x: int
    beyond_mr: int
    x: float
    mr: float | None
    xbar: float
    mr_bar: float | None


class _BinRow(NamedTuple):
    """One histogram bin of the focus group: index, devices, passed, failed, bin width."""

    bin: int
    n: int
    passed: int
    failed: int
    width: float


class _BoxRow(NamedTuple):
    """One device σ of one of the focus group's recent batches."""

    batch: int
    sigma: float


@dataclass(frozen=True)
class _Part:
    """One named branch of the statement: a SELECT over its CTEs giving `row`'s columns."""

    name: str
    row: Any  # a NamedTuple class: its _fields name the columns
    sql: str
    params: tuple = ()


def _sums_part(name: str, source: str, key: str) -> _Part:
    sums, params = _verdict_sums()
    return _Part(
        name,
        _GroupSums,
        f"SELECT model, profile_id, {key}, COUNT(*), {sums} FROM {source}"  # noqa: S608
        f" GROUP BY model, profile_id, {key}",
        params,
    )


def _failure_part() -> _Part:
    return _Part(
        "failure",
        _FailureRow,
        "SELECT cause, id, n, s1, sigma FROM ("
        " SELECT cause, id, sigma, COUNT(*) OVER (PARTITION BY cause) AS n,"
        " SUM(sigma) OVER (PARTITION BY cause) AS s1,"
        " ROW_NUMBER() OVER (PARTITION BY cause ORDER BY sigma DESC, id) AS w"
        " FROM fl) x WHERE w = 1",
    )


def _point_part(points: int) -> _Part:
    return _Part(
        "point",
        _PointRow,
        "SELECT seq, id, n, bx, bmr, x, mr, xbar, mrbar FROM s3 WHERE seq > n - %s",
        (max(int(points), 1),),
    )


def _bin_part() -> _Part:
    return _Part(
        "bin",
        _BinRow,
        "SELECT FLOOR(sigma / w + %s), COUNT(*),"
        " SUM(CASE WHEN verdict = %s THEN 1 ELSE 0 END),"
        " SUM(CASE WHEN verdict = %s THEN 1 ELSE 0 END), MAX(w)"
        " FROM fd CROSS JOIN wv GROUP BY 1",
        (_EDGE_NUDGE, PASS, FAIL),
    )


def _box_part(batches: int) -> _Part:
    return _Part(
        "box",
        _BoxRow,
        "SELECT batch, sigma FROM fd WHERE batch IN (SELECT batch FROM fd"
        " WHERE batch IS NOT NULL GROUP BY batch"
        " ORDER BY MAX(tested_at) DESC, batch DESC LIMIT %s)",
        (batches,),
    )


def _tallied(f: StatsFilter) -> bool:
    """Whether the maintained :class:`~dynerr_web.insight.stats.models.RunTally` rows hold the
    figures of `f`: it restricts nothing but their key (model, batch, profile, bench)."""
    return f.operator is None and f.date_from is None and f.date_to is None


def _tallies(f: StatsFilter) -> QuerySet:
    return RunTally.objects.filter(f.device_q() & f.run_q()).order_by()


def _tally_bench_part(f: StatsFilter) -> _Part:
    """Part ``bench`` from the maintained tallies: the sums of their rows per model, profile
    and bench (the same rows as :func:`_sums_part` over ``c``, without reading the runs)."""
    qs = (
        _tallies(f)
        .values("device_model_id", "profile_id", "bench_id")
        .annotate(
            n=Sum("counting"),
            ok=Sum("passed"),
            bad=Sum("failed"),
            nt=Sum("no_tolerance"),
            s1=Sum("sigma_sum"),
            s2=Sum("sigma_sq_sum"),
            lo=Min("sigma_min"),
            hi=Max("sigma_max"),
        )
        .filter(n__gt=0)
    )
    sql, params = qs.query.sql_with_params()
    return _Part("bench", _GroupSums, sql, tuple(params))


def _parts(f: StatsFilter, *, batches: int, points: int) -> tuple[_Part, ...]:
    """The statement's parts; a new statistic is one more here (and its ``_…_from``)."""
    bench = _tally_bench_part(f) if _tallied(f) else _sums_part("bench", "c", "bench_id")
    return (
        _sums_part("deciding", "d", "batch"),
        bench,
        _failure_part(),
        _point_part(points),
        _bin_part(),
        _box_part(batches),
    )


@dataclass(frozen=True)
class _Pass:
    """The aggregated rows of :func:`_pass`, by part name (``p["bench"]``), each a named
    tuple of its part's row type."""

    rows: dict[str, tuple]

    def __getitem__(self, part: str) -> tuple:
        return self.rows.get(part, ())


def _pass(
    f: StatsFilter,
    tol: ToleranceMap,
    *,
    bins: int = 30,
    batches: int = BOX_BATCHES,
    points: int = CONTROL_POINTS,
) -> _Pass:
    """One SQL statement over the counting runs of the filter (see :class:`_Pass`).

    ``c`` is the ORM's query of the counting runs with their verdicts
    (:func:`_counting_rows`); ``d`` its deciding runs (:func:`_deciding_rows`). The rest is
    plain aggregation:

    - the *focus* group (``fg``) is the largest (model, profile) group of ``d`` — with the
      filter naming a model and a profile, that one — ties to the lower model and profile id;
    - failure causes (:func:`failure_categories` states the rule) come from the failed
      deciding runs joined to their analysis results;
    - the histogram bins the focus group's σ as ``FLOOR(σ/w + 1e-9)``: bin ``i`` holds
      ``i·w ≤ σ < (i+1)·w``, a σ within 1e-9 of a bin of an edge counting as on it (as
      ``numpy.histogram`` does); ``w`` is the smallest of :data:`_WIDTHS` not below
      (max(σ max, σ limit) − σ min)/`bins` (:func:`nice_bin_width`);
    - the I-MR chart orders the focus group by ``tested_at`` then id; ``LAG`` gives the
      moving ranges, windowed averages the centre lines ([1] §6.4), windowed sums the points
      beyond the limits over every run; the last `points` rows come back;
    - the boxes take the σ of the focus group's `batches` most recently tested batches.
    """
    ar = connection.ops.quote_name(AnalysisResult._meta.db_table)
    drift, motion, noise = (_band_fraction(b) for b in ("drift", "motion", "noise"))
    code = {k: i for i, k in enumerate(_CAUSES)}
    names = ", ".join(f"{src} AS {name}" for src, name in _COUNTING_COLUMNS)
    deciding, ranked = _deciding_rows(f, tol)
    # c (every counting run) is read by one part only, so the database streams it into that
    # aggregate; d (one row per device) is the one materialised. With the tallies holding
    # that part (:func:`_tallied`) the runs are not read at all.
    st = _Statement().add("WITH")
    if not _tallied(f):
        st.add(f"c AS (SELECT {names} FROM (").add_query(_counting_rows(f, tol))  # noqa: S608
        st.add(") c0),")
    st.add(f"d AS (SELECT {names} FROM (").add_query(deciding)  # noqa: S608
    st.add(f") c1{' WHERE rank = 1' if ranked else ''}),")
    # Failed deciding runs and their cause.
    st.add(
        "fl AS (SELECT d.id, d.sigma, CASE"
        " WHEN d.sigma_limit IS NOT NULL AND d.sigma <= d.sigma_limit"
        " AND d.mean_limit IS NOT NULL AND d.abs_mean > d.mean_limit THEN %s",
        code["mean"],
    )
    st.add(
        f"WHEN {drift[0]} >= %s AND {drift[0]} >= {noise[0]} THEN %s",
        *drift[1],
        FINDING_SHARE,
        *drift[1],
        *noise[1],
        code["drift"],
    )
    st.add(f"WHEN {noise[0]} >= %s THEN %s", *noise[1], FINDING_SHARE, code["noise"])
    st.add(f"WHEN {drift[0]} >= %s THEN %s", *drift[1], FINDING_SHARE, code["drift"])
    st.add(f"WHEN {motion[0]} IS NOT NULL THEN %s", *motion[1], code["motion"])
    st.add(
        f"ELSE %s END AS cause FROM d LEFT JOIN {ar} ON {ar}.run_id = d.id WHERE d.verdict = %s),",
        code["unclassified"],
        FAIL,
    )
    # The focus group, its runs in test order and its histogram width.
    st.add(
        "fg AS (SELECT model, profile_id, MIN(sigma) AS lo,"
        " CASE WHEN MAX(sigma_limit) > MAX(sigma) THEN MAX(sigma_limit) ELSE MAX(sigma) END"
        " AS hi FROM d GROUP BY model, profile_id"
        " ORDER BY COUNT(*) DESC, model, COALESCE(profile_id, 0) LIMIT 1),"
        " fd AS (SELECT d.* FROM d JOIN fg ON d.model = fg.model"
        " AND COALESCE(d.profile_id, 0) = COALESCE(fg.profile_id, 0)),"
    )
    ladder = " ".join("WHEN raw <= %s THEN %s" for _ in _WIDTHS)
    st.add(
        f"wv AS (SELECT CASE {ladder} ELSE raw END AS w FROM (SELECT"  # noqa: S608
        " CASE WHEN hi > lo THEN hi - lo WHEN hi <> 0 THEN ABS(hi) ELSE 1 END"
        " / %s * (1 - 1e-9) AS raw FROM fg) r),",
        *(v for w in _WIDTHS for v in (w, w)),
        float(bins),
    )
    st.add(
        "s1 AS (SELECT id, sigma AS x, ROW_NUMBER() OVER (ORDER BY tested_at, id) AS seq,"
        " ABS(sigma - LAG(sigma) OVER (ORDER BY tested_at, id)) AS mr FROM fd),"
        " s2 AS (SELECT s1.*, COUNT(*) OVER () AS n, AVG(x) OVER () AS xbar,"
        " AVG(mr) OVER () AS mrbar FROM s1),"
        " s3 AS (SELECT s2.*, SUM(CASE WHEN x > xbar + %s * mrbar OR x < xbar - %s * mrbar"
        " THEN 1 ELSE 0 END) OVER () AS bx,"
        " SUM(CASE WHEN mr > %s * mrbar THEN 1 ELSE 0 END) OVER () AS bmr FROM s2)",
        E2,
        E2,
        D4,
    )
    # The parts, one UNION ALL branch each, tagged by their index and padded with NULLs to
    # the widest; the first (widest) part's typed columns set the types of the UNION.
    parts = _parts(f, batches=batches, points=points)
    width = max(len(q.row._fields) for q in parts)
    assert len(parts[0].row._fields) == width
    for i, q in enumerate(parts):
        pad = ", NULL" * (width - len(q.row._fields))
        st.add(
            f"{'UNION ALL ' if i else ''}SELECT %s, x.*{pad} FROM ({q.sql}) x",  # noqa: S608
            i,
            *q.params,
        )
    rows: dict[str, list] = {}
    for r in st.fetch():  # aggregated rows: groups × batches, benches, causes, bins, points
        q = parts[int(r[0])]
        rows.setdefault(q.name, []).append(q.row(*r[1 : 1 + len(q.row._fields)]))
    return _Pass({k: tuple(v) for k, v in rows.items()})
