"""Replay outputs: ASAM MDF 4 (read back by asammdf) and ``--mode all`` (every mode over one
decode, one table), on the simulator's frames written as a real candump log."""

from __future__ import annotations

import can
import numpy as np
import pytest
from asammdf import MDF

from estimator.cli import main
from estimator.service.demo import truth_table
from estimator.service.estimates import COLUMNS, ESTIMATES, FLAGS, UNITS, read_csv, write_columns
from estimator.service.replay import replay
from estimator.service.replay_modes import read_mode_csv, replay_configs
from estimator.service.replay_output import CHUNK, read_mdf
from estimator.service_config import DEFAULT_SERVICE
from estimator.variants import VARIANTS


@pytest.fixture(scope="module")
def candump(tmp_path_factory, weave):
    path = tmp_path_factory.mktemp("out") / "weave.log"
    with can.Logger(str(path)) as writer:
        for f in weave.frames:
            writer(f)
    return path


def test_the_mdf_file_holds_the_csv_rows_bit_for_bit_with_units(tmp_path, candump,
                                                                 service_config):
    csv, mf4 = tmp_path / "est.csv", tmp_path / "est.mf4"
    result = replay(candump, service_config, out=[csv, mf4], keep_rows=True)
    assert result.rows == result.cycles > 500
    table = read_csv(csv)
    kept = result.recorder.arrays()
    with MDF(mf4) as mdf:
        assert len(mdf.groups) == 1
        for name in ESTIMATES:
            sig = mdf.get(name)
            assert sig.unit == UNITS[name]
            assert np.array_equal(sig.timestamps, table["t"])
            assert np.array_equal(sig.samples, table[name], equal_nan=True), name
            assert np.array_equal(sig.samples, kept[name], equal_nan=True), name
        for flag in FLAGS:
            sig = mdf.get(f"valid_{flag}")
            assert sig.samples.dtype == np.uint8
            assert np.array_equal(sig.samples.astype(bool), kept[f"valid_{flag}"]), flag


def test_mdf_by_extension_through_the_cli_crosses_chunk_boundaries(tmp_path, weave):
    frames = list(weave.frames)
    span = frames[-1].timestamp - frames[0].timestamp + 0.01
    # the weave twice in one clock: more cycles than one chunk holds
    copies = (CHUNK // 600) + 1
    log = tmp_path / "long.log"
    with can.Logger(str(log)) as writer:
        for k in range(copies):
            for f in frames:
                writer(can.Message(timestamp=f.timestamp + k * span,
                                   arbitration_id=f.arbitration_id, data=f.data,
                                   is_extended_id=f.is_extended_id))
    out, csv = tmp_path / "est.mf4", tmp_path / "est.csv"
    assert main(["replay", str(log), "--out", str(out), "--no-progress"]) == 0
    assert main(["replay", str(log), "--out", str(csv), "--no-progress"]) == 0
    table = read_csv(csv)
    assert len(table["t"]) > CHUNK
    (back,) = read_mdf(out).values()
    for name in COLUMNS:
        assert np.array_equal(back[name], table[name], equal_nan=True), name


def test_mode_all_gives_each_mode_the_rows_of_its_own_replay_bit_for_bit(tmp_path, candump,
                                                                         capsys, weave):
    both, truth = tmp_path / "all.csv", tmp_path / "truth.csv"
    write_columns(truth, truth_table(weave.truth))
    assert main(["replay", str(candump), "--out", str(both), "--mdf", str(tmp_path / "all.mf4"),
                 "--mode", "all", "--truth", str(truth), "--no-progress"]) == 0
    text = capsys.readouterr().out
    assert "x 4 modes" in text
    assert [line for line in text.splitlines() if line.startswith("mode ")] == [
        f"mode {m}:" for m in VARIANTS]                 # one error table per mode
    header = both.read_text().splitlines()[0].split(",")
    assert header == ["t", "mode", *COLUMNS[1:]]
    tables = read_mode_csv(both)
    mdf = read_mdf(tmp_path / "all.mf4")
    assert list(tables) == list(VARIANTS) == list(mdf)
    for mode in VARIANTS:
        own = tmp_path / f"{mode}.csv"
        assert main(["replay", str(candump), "--out", str(own), "--mode", mode,
                     "--no-progress"]) == 0
        alone = read_csv(own)
        for name in COLUMNS:
            assert np.array_equal(tables[mode][name], alone[name], equal_nan=True), (mode, name)
            assert np.array_equal(mdf[mode][name], alone[name], equal_nan=True), (mode, name)
    # the modes differ (the test would pass on four copies of one mode otherwise)
    assert not np.array_equal(tables["paper"]["vy"], tables["fused"]["vy"])


def test_mode_all_follows_the_restarts_of_a_second_segment(tmp_path, weave):
    """Two logs concatenated (the clock restarts): every mode restarts with the service, and
    runs the second as it ran the first; fused keeps what its self-calibration learnt across
    the restart (as a daemon restart restores it), so its second run is the first's within
    what the first log taught it, with the same validity (the restart's warm-up)."""
    log = tmp_path / "two.log"
    with can.Logger(str(log)) as writer:
        for f in list(weave.frames) * 2:
            writer(f)
    config, also = replay_configs(DEFAULT_SERVICE, "all")
    out = tmp_path / "all.csv"
    result = replay(log, config, out=out, also=also)
    assert result.service.segments == 2 and result.service.restarts == 1
    for mode, table in read_mode_csv(out).items():
        n = len(table["t"]) // 2
        assert np.array_equal(table["valid_vx"][:n], table["valid_vx"][n:]), mode
        for name in ("vx", "vy", "roll"):
            first, second = table[name][:n], table[name][n:]
            if mode == "fused":
                np.testing.assert_allclose(second, first, atol=0.02, err_msg=name)
            else:
                assert np.array_equal(first, second, equal_nan=True), (mode, name)
