"""The control side's NMEA 0183 reading (dp_observer/nmea_input.py): the vessel side's
sentences (dp_plant/nmea.py) back to the local frame with their std, and every bad input of
issue 26's item 4 refused, counted, never a number."""

from __future__ import annotations

import csv
import math
from datetime import UTC, datetime, timedelta
from pathlib import Path

import numpy as np
import pytest

from dp_common.gnss import Datum
from dp_hil.cli import main
from dp_observer.nmea_input import NmeaInput, read_log
from dp_plant.nmea import heading_sentences, position_sentences

T0 = datetime(2026, 12, 22, 23, 59, 59, tzinfo=UTC)  # across midnight too
DATUM = Datum()


def cycle(k: int, north: float | None, east: float | None, heading_deg: float = 30.0) -> list[str]:
    t = T0 + timedelta(seconds=0.1 * k)
    return [
        *position_sentences(t, DATUM, north, east, 0.02, (0.1, 0.0)),
        *heading_sentences(math.radians(heading_deg), 0.0),
    ]


def test_a_clean_stream_comes_back_in_the_local_frame_with_its_std() -> None:
    lines = [s for k in range(20) for s in cycle(k, 1.0 + 0.01 * k, -2.0)]
    samples, counts = read_log(lines, DATUM)
    assert len(samples) == 20 and counts["accepted"] == 20
    assert sum(counts.values()) == 20  # nothing refused
    for k, s in enumerate(samples):
        assert s.t == pytest.approx(0.1 * k, abs=1e-6)  # over midnight: 23:59:59 + 0.1 k
        assert s.eta is not None
        assert s.eta[0] == pytest.approx(1.0 + 0.01 * k, abs=1e-3)
        assert s.eta[1] == pytest.approx(-2.0, abs=1e-3)
        assert s.eta[2] == pytest.approx(math.radians(30.0))
        assert s.std[0] == 0.02  # GST's, not HDOP's


def test_every_bad_input_is_refused_and_counted() -> None:
    good = [cycle(k, 0.01 * k, 0.0) for k in range(12)]
    lines = [s for c in good[:2] for s in c]
    gga = good[2][0].strip()
    broken = gga[:-2] + ("00" if gga[-2:] != "00" else "11")  # its checksum no longer holds
    lines += [broken, *good[2][1:]]
    lines += ["$GPGGA,garbage", "not nmea at all", *good[3]]  # malformed
    lines += [s for s in cycle(4, None, None)]  # a receiver without a fix
    lines += [s for s in cycle(5, 500.0, 0.0)]  # 500 m in 0.1 s: a datum jump
    lines += [s for c in good[6:7] for s in c]
    lines += [s for k in range(7, 12) for s in cycle(k, 0.06, 0.0)]  # frozen for 6 fixes
    lines += [s for s in cycle(12, 0.12, 0.0, heading_deg=math.nan)]
    reader = NmeaInput(DATUM)
    samples = [x for line in lines for x in reader.feed(line)]
    c = reader.counts
    assert c["checksum"] == 1 and c["malformed"] == 2 and c["no_fix"] == 1
    assert c["jump"] == 1 and c["frozen"] >= 1
    for s in samples:  # never a NaN: a refused fix is a sample without one
        assert s.eta is None or all(math.isfinite(v) for v in s.eta)
    without = [s for s in samples if s.eta is None]
    assert len(without) >= c["no_fix"] + c["jump"] + c["frozen"]


def test_dp_hil_nmea_replay_runs_a_log_through_the_estimator(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    log = tmp_path / "feed.nmea"
    noise = np.random.default_rng(3).normal(0.0, 0.02, (200, 2))  # as GST states it
    lines = [
        s.strip()
        for k in range(200)
        for s in cycle(k, 0.002 * math.sin(0.05 * k) + noise[k, 0], noise[k, 1])
    ]
    log.write_text("\n".join([*lines[:40], "$GPGGA,broken*00", *lines[40:]]) + "\n")
    assert main(["nmea-replay", str(log), "--out", str(tmp_path / "out")]) == 0
    rows = list(csv.reader((tmp_path / "out" / "replay.csv").open()))
    assert rows[0][:2] == ["t_s", "north_m"] and len(rows) == 201
    estimate = [float(r[4]) for r in rows[1:]]
    assert all(math.isfinite(v) for v in estimate) and max(map(abs, estimate)) < 0.05
    out = capsys.readouterr()
    assert "200 samples (200 fixes)" in out.out and "checksum 1" in out.out


def test_bad_replay_input_is_one_line_exit_2(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    assert main(["nmea-replay", str(tmp_path / "missing.nmea")]) == 2
    assert "no such file or bag" in capsys.readouterr().err
    empty = tmp_path / "nofix.nmea"
    empty.write_text("".join(cycle(0, None, None)))
    assert main(["nmea-replay", str(empty), "--out", str(tmp_path)]) == 2
    err = capsys.readouterr().err.strip()
    assert "no position fix" in err and err.count("\n") == 0
