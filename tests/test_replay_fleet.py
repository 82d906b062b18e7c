"""``estimator replay DIR --out-dir OUT``: a fleet of real logs (the simulator's frames as
candump, BLF and ASC files, one with a bad line, one empty) on a local Dask cluster of several
worker processes; one table; the same estimates as one replay each; resumable."""

from __future__ import annotations

import json
import os
import re

import can
import pytest
from dask.distributed import LocalCluster

from estimator.cli import main
from estimator.cli.replay import EXIT_DATA_LOST


def _write(path, frames):
    with can.Logger(str(path)) as writer:
        for f in frames:
            writer(f)
    return path


@pytest.fixture(scope="module")
def fleet_dir(tmp_path_factory, weave):
    d = tmp_path_factory.mktemp("fleet")
    frames = list(weave.frames)
    _write(d / "a.log", frames)
    _write(d / "b.blf", frames[:3000])
    _write(d / "c.asc", frames[1000:])
    bad = _write(d / "d.log", frames)
    lines = bad.read_bytes().split(b"\n")
    lines[len(lines) // 2] = b"(12.5) vcan0 1A"          # one truncated line
    bad.write_bytes(b"\n".join(lines))
    (d / "e.log").write_text("")                        # no frames
    (d / "notes.txt").write_text("not a log")           # not a log suffix: not picked up
    return d


@pytest.fixture(scope="module")
def cluster():
    with LocalCluster(n_workers=3, threads_per_worker=1, processes=True,
                      dashboard_address=None, memory_limit=0) as c:
        yield c


def _rows(text):
    return {m[1]: m[2] for m in re.finditer(r"^(\S+)\s+(ok|data lost|error)\b", text, re.M)}


def test_a_fleet_on_a_dask_cluster_gives_each_log_its_own_replay(fleet_dir, cluster, tmp_path,
                                                                 capsys):
    out = tmp_path / "out"
    rc = main(["replay", str(fleet_dir), "--out-dir", str(out), "--scheduler",
               cluster.scheduler_address, "--format", "csv,mf4", "--no-progress"])
    text = capsys.readouterr().out
    assert rc == EXIT_DATA_LOST, text                  # d.log lost a line, e.log had no frames
    assert _rows(text) == {"a.log": "ok", "b.blf": "ok", "c.asc": "ok", "d.log": "data lost",
                           "e.log": "error"}, text
    assert "e.log: no frames in the log" in text
    assert re.search(r"^d\.log .* 1 .*first bad line \d+: not a candump frame", text, re.M)
    assert "5 logs, 2 with errors or data lost" in text
    # each log's CSV is byte for byte what `estimator replay LOG --out` writes of it
    for name in ("a.log", "b.blf", "c.asc", "d.log"):
        one = tmp_path / f"{name}.csv"
        main(["replay", str(fleet_dir / name), "--out", str(one), "--no-progress"])
        assert (out / f"{name}.csv").read_bytes() == one.read_bytes(), name
        assert (out / f"{name}.mf4").stat().st_size > 0
        record = json.loads((out / f"{name}.done.json").read_text())
        assert record["summary"]["cycles"] > 200
    assert not (out / "e.log.csv").exists() and not (out / "e.log.done.json").exists()
    assert not list(out.glob(".*partial*"))
    capsys.readouterr()
    # resumable: a second run replays only what is not complete (e.log), then a touched log
    main(["replay", str(fleet_dir), "--out-dir", str(out), "--scheduler",
          cluster.scheduler_address, "--format", "csv,mf4", "--no-progress", "--lenient"])
    text = capsys.readouterr().out
    assert "(1 replayed, 4 already complete)" in text, text
    st = os.stat(fleet_dir / "a.log")
    os.utime(fleet_dir / "a.log", ns=(st.st_atime_ns, st.st_mtime_ns + 10**9))
    (out / "b.blf.mf4").write_bytes(b"cut")                 # an output that is not complete
    assert main(["replay", str(fleet_dir / "*.[lb]*"), "--out-dir", str(out), "--scheduler",
                 cluster.scheduler_address, "--format", "csv,mf4", "--no-progress",
                 "--lenient"]) == 0
    text = capsys.readouterr().out
    assert "(3 replayed, 1 already complete)" in text, text    # a, b and e; d is complete
    assert _rows(text)["d.log"] == "data lost"


def test_the_default_local_cluster_and_a_glob(fleet_dir, tmp_path, capsys):
    out = tmp_path / "out"
    rc = main(["replay", str(fleet_dir / "[ab].*"), "--out-dir", str(out), "--workers", "2",
               "--no-progress", "--mode", "all"])
    text = capsys.readouterr().out
    assert rc == 0, text
    assert _rows(text) == {"a.log": "ok", "b.blf": "ok"}
    header = (out / "a.log.csv").read_text().splitlines()[0]
    assert header.startswith("t,mode,vx,")


def test_a_fleet_needs_an_output_directory(fleet_dir, caplog):
    assert main(["replay", str(fleet_dir), "--out", "x.csv"]) == 2
    assert "need --out-dir DIR" in caplog.text
