"""`estimator replay` and `estimator demo` from the command line; the progress bar."""

import io
import re
import subprocess
import sys
from pathlib import Path

import can
import cantools
import numpy as np
import pytest

from estimator.cli import main
from estimator.service.demo import truth_table
from estimator.service.estimates import ESTIMATES, read_csv, write_columns
from estimator.service.replay import Progress

sys.path.insert(0, str(Path(__file__).resolve().parent / "hil"))
import bounds  # noqa: E402  (tests/hil/bounds.py: the RMS bounds, shared with the HIL lane)


@pytest.fixture(scope="module")
def recorded(tmp_path_factory, weave):
    d = tmp_path_factory.mktemp("replay")
    log = d / "weave.log"
    with can.Logger(str(log)) as writer:
        for f in weave.frames:
            writer(f)
    truth = d / "truth.csv"
    write_columns(truth, truth_table(weave.truth))
    return log, truth


def test_replay_writes_estimates_and_prints_errors_against_the_truth(recorded, tmp_path,
                                                                      capsys):
    log, truth = recorded
    out = tmp_path / "est.csv"
    rc = main(["replay", str(log), "--out", str(out), "--truth", str(truth), "--no-progress"])
    assert rc == 0
    text = capsys.readouterr().out
    assert "frames: 6010 read, 6010 decoded, 0 rejected, 0 unmapped; 0 bad lines skipped" in text
    assert "cycles: 600 stepped (600 estimator steps, 0 restarts) in 1 segment," in text
    steady = re.search(r"steady cycles run in one compiled loop: (\d+) of 600\n", text)
    assert steady and 590 <= int(steady.group(1)) < 600       # all but the first steps
    table = {ln.split()[0]: ln.split() for ln in text.splitlines() if ln.split()
             and ln.split()[0] in ESTIMATES}
    assert set(table) == set(ESTIMATES) & set(read_csv(truth))   # every estimate with a truth
    assert {"vx", "vy", "yaw_rate", "roll", "fx_fl", "fy_rr"} <= set(table)
    assert float(table["yaw_rate"][2]) < bounds.RMS_BOUNDS["yaw_rate"]   # RMS, the loop test's
    est = read_csv(out)
    assert len(est["t"]) == 600 and np.isfinite(est["vx"]).all()
    assert est["valid_vx"][-1] == 1.0


def test_replay_of_an_unreadable_log_exits_2(tmp_path, caplog):
    import gc

    junk = tmp_path / "junk.log"
    junk.write_text("this is no candump log\n")
    assert gc.isenabled()
    rc = main(["replay", str(junk), "--out", str(tmp_path / "o.csv"), "--no-progress"])
    assert rc == 2 and "junk.log" in caplog.text
    assert gc.isenabled()       # the replay holds the collector off only while it runs
    other = tmp_path / "drive.xyz"
    other.write_text("x")
    assert main(["replay", str(other), "--out", str(tmp_path / "o.csv")]) == 2
    assert "not a log python-can reads" in caplog.text


def test_replay_plot_needs_matplotlib(recorded, tmp_path, capsys):
    log, truth = recorded
    png = tmp_path / "est.png"
    args = ["replay", str(log), "--out", str(tmp_path / "e.csv"), "--truth", str(truth),
            "--plot", str(png), "--no-progress"]
    try:
        import matplotlib  # noqa: F401
    except ImportError:
        with pytest.raises(SystemExit) as exc:
            main(args)
        assert exc.value.code == 1
        assert "pip install 'vse4wid[plots]'" in capsys.readouterr().err
        assert not (tmp_path / "e.csv").exists()       # said so before doing anything
    else:
        assert main(args) == 0
        assert png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"


class Terminal(io.StringIO):
    def isatty(self):
        return True


def test_progress_bar_redraws_on_a_terminal_and_writes_lines_elsewhere():
    tty = Terminal()
    p = Progress(1000, tty, after=0.0)
    p.update(250, 10)
    p.update(1000, 40)
    p.close()
    text = tty.getvalue()
    assert text.startswith("\rreplay [") and "100.0 %" in text and text.endswith("\n")
    assert "#" * 30 in text
    pipe = io.StringIO()
    p = Progress(1000, pipe, after=0.0)
    for done in range(0, 1001, 50):
        p.update(done, done)
    lines = pipe.getvalue().splitlines()
    assert lines[0] == "replay: 0 %, 0 frames" and lines[-1] == "replay: 100 %, 1000 frames"
    assert len(lines) == 11                          # one line per 10 %
    quiet = io.StringIO()
    p = Progress(1000, quiet, after=60.0)            # a short replay shows nothing
    p.update(500, 5)
    assert quiet.getvalue() == ""


def test_demo_prints_the_error_table(capsys, tmp_path):
    out_log = tmp_path / "outputs.log"
    rc = main(["demo", "--maneuver", "standstill_banked", "--save-output", str(out_log)])
    assert rc == 0
    # its output log decodes with cantools' own command line, from our DBC alone
    decoded = subprocess.run([sys.executable, "-m", "cantools", "decode",
                              str(Path(__file__).resolve().parents[1] / "dbc" / "estimator.dbc")],
                             stdin=out_log.open(), capture_output=True, text=True, timeout=120)
    assert decoded.returncode == 0
    assert "Unknown frame id" not in decoded.stdout
    frames = len(out_log.read_text().splitlines())
    classic = [m for m in cantools.database.load_file(
        str(Path(__file__).resolve().parents[1] / "dbc" / "estimator.dbc")).messages
        if not m.is_fd]
    assert len(classic) >= 7                         # the classic messages
    cycles = decoded.stdout.count("EST_STATUS(")
    assert cycles > 900
    # each every cycle, the calibration's (GenMsgCycleTime 100 against 10) every 10th
    assert frames == sum(-(-cycles // (m.cycle_time // 10)) for m in classic)
    out = capsys.readouterr().out
    assert "errors against the truth" in out
    rows = [ln.split() for ln in out.splitlines() if ln.split() and ln.split()[0] in ESTIMATES]
    # every estimate the simulator has a truth for (the friction outputs have none)
    assert {r[0] for r in rows} == {n for n in ESTIMATES
                                    if not n.startswith(("friction_use", "mu_"))}
    roll = next(r for r in rows if r[0] == "roll")
    assert int(roll[4]) > 800 and float(roll[2]) < 0.01   # RMS rad; samples after 1 s of 10 s


def test_bench_loop_writes_the_figures_keyed_by_rate(tmp_path, capsys):
    out = tmp_path / "loop.json"
    rc = main(["bench", "loop", "--seconds", "0.5", "--rates", "100,1000",
               "--maneuver", "standstill_banked", "--floor-seconds", "0.3", "--json", str(out)])
    assert rc == 0
    import json

    data = json.loads(out.read_text())
    assert set(data) == {"100", "1000", "machine"}      # bench.report.write_json's machine block
    rates = {k: v for k, v in data.items() if k != "machine"}
    for rate, r in rates.items():
        for key in ("cpu_share", "lateness_p99_ms", "lateness_max_ms", "missed_fraction"):
            assert isinstance(r[key], float) and r[key] >= 0.0, (rate, key)
        assert 0.0 <= r["cpu_share"] <= 1.5 and 0.0 <= r["missed_fraction"] <= 1.0
        assert 0.0 <= r["cpu_share_running"] <= 1.5 and r["late_frames"] >= 0
        assert r["cycles"] > 0 and r["frames_in"] > 0
        assert 0.0 <= r["floor_missed_fraction"] <= 1.0 and r["floor_lateness_p99_ms"] >= 0.0
    assert 0.0 < data["100"]["replay_speed"] < float("inf")    # a figure, not a speed test
    assert "replay of a 100 Hz log" in capsys.readouterr().out
