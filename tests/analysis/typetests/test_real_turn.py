"""Follow-up of a real gyro-compass against a Seapath on a real turn.

Data: R/V Sikuliaq, cruise SKQ201822S, 2018-12-06 (openrvdas commit 1bb0ce5c, see the
folder's SOURCE.md): gyro_1 $HEHDT at 2 Hz and the Seapath $GPHDT at 1 Hz, logger time
"2018-12-06T00:00:00.0117Z". In these 500 s the ship swings between 86° and 95.5° at up to
±0.3°/s. Truth: the same definitions recomputed by plain loops over the file lines (the
gyro interpolated onto each Seapath time by a two-pointer walk), and the lag by a second
method: the least-squares slope of ε on the rate over all samples (−0.40 s when computed,
2026-12). The negative lag says the Seapath's logged heading trails the gyro's by ≈0.4 s
on the loggers' clocks: a timing offset of the pair, not the gyro's own follow-up.
"""

import math
from datetime import datetime

import pytest

from analysis.readers import read_log
from analysis.typetests import follow_up

FOLDER = "openrvdas-skq201822s"


def _hdt(path):
    out = []
    for raw in path.read_text(encoding="ascii").splitlines():
        stamp, sentence = raw.split(" ", 1)
        if sentence[3:7] != "HDT,":
            continue
        when = datetime.strptime(stamp[:-1][:26], "%Y-%m-%dT%H:%M:%S.%f")
        out.append((when, float(sentence.split(",")[1])))
    return out


def _by_loops(gyro, seapath, rate, tol):
    t0 = gyro[0][0]
    gt = [(w - t0).total_seconds() for w, _ in gyro]
    gv = [v for _, v in gyro]
    x = [v for _, v in seapath]
    y = []
    j = 0
    for w, _ in seapath:
        s = (w - t0).total_seconds()
        while j + 2 < len(gt) and gt[j + 1] < s:
            j += 1
        f = (s - gt[j]) / (gt[j + 1] - gt[j])
        y.append(gv[j] + f * (gv[j + 1] - gv[j]))
    n = len(x)
    w = [x[1] - x[0]] + [(x[i + 1] - x[i - 1]) / 2 for i in range(1, n - 1)] + [x[-1] - x[-2]]
    e = [b - a for a, b in zip(x, y, strict=True)]
    rest = [e[i] for i in range(n) if abs(w[i]) < 0.05]
    b = sum(rest) / len(rest)
    on = [i for i in range(n) if abs(abs(w[i]) - rate) <= tol * rate]
    fue = max(abs(e[i] - b) for i in on)
    lag = -sum((e[i] - b) * math.copysign(1, w[i]) for i in on) / sum(abs(w[i]) for i in on)
    mw, me = sum(w) / n, sum(e) / n
    slope = sum((wi - mw) * (ei - me) for wi, ei in zip(w, e, strict=True)) / sum(
        (wi - mw) ** 2 for wi in w
    )
    return x, y, fue, lag, b, -slope


@pytest.mark.parametrize("rate", [0.1, 0.2])
def test_gyro_follow_up_on_a_real_turn(real_data, rate):
    folder = real_data / FOLDER
    gp = folder / "SKQ201822S_gyro_1-2018-12-06.log"
    sp = folder / "SKQ201822S_ins_seapath_position-2018-12-06.log"
    g = read_log(gp, quantity="heading").channels["heading"]
    s = read_log(sp, quantity="heading").channels["heading"]
    offset = (s.t0 - g.t0).total_seconds()
    import numpy as np

    y = np.interp(s.t + offset, g.t, g.values)
    r = follow_up(s.values, y, 1.0, rate_dps=rate, tolerance=0.5)
    x_loop, y_loop, fue, lag, b, lag2 = _by_loops(_hdt(gp), _hdt(sp), rate, 0.5)
    assert len(x_loop) == s.values.size == 500
    assert y == pytest.approx(y_loop, abs=1e-9)
    assert r.offset_deg == pytest.approx(b, abs=1e-9)
    assert r.follow_up_error_deg == pytest.approx(fue, abs=1e-9)
    assert r.lag_s == pytest.approx(lag, abs=1e-9)
    # second method: the regression slope over the whole record, within 0.05 s
    assert r.lag_s == pytest.approx(lag2, abs=0.05)
    assert -0.5 < r.lag_s < -0.3
    assert r.verdict == "pass"  # 0.07–0.14° ≪ 0.5° at these rates
