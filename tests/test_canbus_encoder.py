"""The output encoder and dbc/estimator.dbc: frames decode with cantools (the library and its
command line, a client we did not write) to the estimates, with counters and checksums."""

from __future__ import annotations

import functools
import math
import re
import subprocess
import sys

import can
import cantools
import numpy as np
import pytest
from canbus_frames import ESTIMATOR_DBC, VEHICLE_DBC, estimator, write_config
from hypothesis import given, settings
from hypothesis import strategies as st

from estimator.calibration.schema import BY_NAME
from estimator.canbus.e2e import CHECKSUMS
from estimator.canbus.encoder import OutputEncoder, ServiceStatus
from estimator.canbus.mapping import INPUT_BIT, INPUTS
from estimator.canbus.output_spec import (
    CALIBRATION_FLAGS,
    CALIBRATION_VALUES,
    ESTIMATE_FLAGS,
    load_output_spec,
    output_signal_known,
)
from estimator.errors import ConfigError
from estimator.facade import OUTPUTS
from estimator.observers.calibration import SelfCalibration
from estimator.signals import OUTPUTS as CATALOGUE
from estimator.signals import columns
from estimator.yamlfile import Section, read_yaml

EST = cantools.database.load_file(str(ESTIMATOR_DBC), strict=True)


def spec(tmp_path, fd=False):
    path = write_config(tmp_path, {"outputs": {"dbc": str(ESTIMATOR_DBC), "fd": fd}})
    return load_output_spec(read_yaml(path).section("outputs"))


FUZZ_SPEC = load_output_spec(Section({"dbc": str(ESTIMATOR_DBC)}, str(ESTIMATOR_DBC),
                                     "outputs"))


def sample_outputs():
    """The real facade with outputs written in place and every estimate valid."""
    est = estimator()
    est.valid.block[:] = True
    out = est.outputs
    out.vx[0], out.vy[0], out.beta[0], out.yaw_rate[0] = 27.777, -0.4321, -0.0155, 0.3333
    out.roll[0], out.grade[0], out.bank[0] = 0.0523, -0.0349, 0.0611
    out.fx[0] = [1234.0, -2345.0, 15.0, 0.0]
    out.fy[0] = [-4000.0, 3990.0, 2500.0, -2510.0]
    return est


def decode_all(frames):
    got = {}
    for f in frames:
        got.update(EST.decode_message(f.arbitration_id, bytes(f.data), decode_choices=False))
    return got


EXPECT = {"Vx": (27.777, 0.005), "Vy": (-0.4321, 0.0005), "Beta": (-0.0155, 5e-5),
          "YawRate": (0.3333, 5e-5), "Roll": (0.0523, 5e-5), "Grade": (-0.0349, 5e-5),
          "Bank": (0.0611, 5e-5), "Fx_FL": (1234.0, 5), "Fx_FR": (-2345.0, 5),
          "Fx_RL": (15.0, 5), "Fx_RR": (0.0, 5), "Fy_FL": (-4000.0, 5), "Fy_FR": (3990.0, 5),
          "Fy_RL": (2500.0, 5), "Fy_RR": (-2510.0, 5)}


def test_estimator_dbc_is_documented_and_apart_from_the_vehicle_ids():
    veh = cantools.database.load_file(str(VEHICLE_DBC))
    assert not {m.frame_id for m in EST.messages} & {m.frame_id for m in veh.messages}
    assert all(0x300 <= m.frame_id <= 0x30F for m in EST.messages)
    for m in EST.messages:
        assert m.comment and m.cycle_time == (100 if m.name.startswith("EST_CALIB") else 10)
        for s in m.signals:
            assert s.comment, (m.name, s.name)
            assert output_signal_known(s.name) or s.name.endswith(("_Counter", "_Checksum"))
            if s.name in EXPECT:
                assert s.unit in ("m/s", "rad", "rad/s", "N")
    # every estimate, validity bit and stale bit is in the classic set and in the FD message
    classic = {s.name for m in EST.messages if not m.is_fd for s in m.signals
               if not s.name.endswith(("_Counter", "_Checksum"))}
    fd = {s.name for m in EST.messages if m.is_fd for s in m.signals
          if not s.name.endswith(("_Counter", "_Checksum"))}
    assert classic == fd
    assert {k.dbc_stale_signal for k in INPUTS.values()} <= classic


@pytest.mark.parametrize("fd", [False, True])
def test_frames_decode_to_the_estimates_with_counters_and_checksums(tmp_path, fd):
    sp = spec(tmp_path, fd)
    est = sample_outputs()
    enc = OutputEncoder(sp, est.outputs, est.valid)
    status = ServiceStatus(cycle_time_s=0.000731, overruns=3, late_cycles=258,
                           rejected_frames=7, send_errors=1,
                           stale_inputs=1 << INPUT_BIT["yaw_rate"])
    for cycle in range(18):
        frames = enc.encode(10.0 + cycle * 0.01, status)
        # the calibration's two frames every 10th cycle (GenMsgCycleTime 100 against 10)
        assert len(frames) == (1 if fd else 11 if cycle % 10 == 0 else 9)
        for f in frames:
            m = EST.get_message_by_frame_id(f.arbitration_id)
            assert f.is_fd == fd and not f.is_extended_id and len(f.data) == m.length
            assert f.timestamp == 10.0 + cycle * 0.01
            assert f.data[0] == CHECKSUMS["crc8_j1850_id"](f.arbitration_id, f.data, 0)
            sent = cycle // 10 if m.name.startswith("EST_CALIB") else cycle
            assert f.data[1] & 0x0F == sent % 16                      # alive counter
    got = decode_all(frames)
    for name, (value, tol) in EXPECT.items():
        assert got[name] == pytest.approx(value, abs=tol), name
    assert got["CycleTime"] == pytest.approx(0.000731, abs=1e-6)
    assert (got["Overruns"], got["LateCycles"], got["RejectedFrames"],
            got["SendErrors"]) == (3, 258 % 256, 7, 1)
    assert got["Stale_YawRate"] == 1 and got["Stale_Ax"] == 0
    assert all(got[f"Valid_{g}"] == 1 and got[f"Saturated_{g}"] == 0
               for g in ("Vx", "Vy", "Beta", "YawRate", "Roll", "Grade", "Bank", "Fx", "Fy"))


def test_nan_is_the_invalid_pattern_and_clipping_is_flagged(tmp_path):
    est = sample_outputs()
    out, valid = est.outputs, est.valid
    out.vx[0] = math.nan
    out.fy[0, 2] = math.inf
    out.roll[0] = 4.0                  # beyond +-3.2767 rad
    out.fx[0, 1] = -1e6
    valid.bank[0] = False
    enc = OutputEncoder(spec(tmp_path), out, valid)
    frames = enc.encode(0.0, ServiceStatus(cycle_time_s=1.0))
    raw = {}
    for f in frames:
        raw.update(EST.decode_message(f.arbitration_id, bytes(f.data), scaling=False,
                                      decode_choices=False))
    got = decode_all(frames)
    chosen = {}
    for f in frames:
        chosen.update(EST.decode_message(f.arbitration_id, bytes(f.data)))
    assert raw["Vx"] == -32768 and chosen["Vx"] == "Invalid"
    assert raw["Fy_RL"] == -2048 and chosen["Fy_RL"] == "Invalid"
    assert got["Valid_Vx"] == 0 and got["Valid_Fy"] == 0 and got["Valid_Bank"] == 0
    assert got["Roll"] == pytest.approx(3.2767) and got["Saturated_Roll"] == 1
    assert got["Fx_FR"] == -20470 and got["Saturated_Fx"] == 1
    assert got["Valid_Roll"] == 1 and got["Saturated_Vx"] == 0
    assert got["CycleTime"] == pytest.approx(0.065535)          # clipped to its range
    assert enc.clipped == 2 and enc.nonfinite == 2


def test_calibration_signals_hold_the_schema_range_and_its_nominal_values_exactly():
    for m in EST.messages:
        for s in m.signals:
            if s.name in CALIBRATION_VALUES:
                q = BY_NAME[CALIBRATION_VALUES[s.name][0]]
                assert s.minimum <= q.lo and s.maximum >= q.hi, (m.name, s.name)
                for value in (q.lo, q.nominal, q.hi):
                    raw = (value - s.offset) / s.scale
                    assert raw == pytest.approx(round(raw), abs=1e-9), (m.name, s.name, value)
    names = {s.name for m in EST.messages for s in m.signals}
    assert set(CALIBRATION_VALUES) | set(CALIBRATION_FLAGS) <= names


@pytest.mark.parametrize("fd", [False, True])
def test_the_self_calibration_goes_out_with_its_validity(tmp_path, fd):
    est = sample_outputs()
    cal = SelfCalibration(1, True)
    learnt = {"radius_scale": [[1.0123, 0.9877, 0.95, 1.05]], "ax_bias": [-0.0731],
              "ay_bias": [0.5], "yaw_rate_bias": [0.00417], "mass_scale": [1.4],
              "cornering_scale": [[0.6, 1.234]]}
    cal.restore(learnt, {"radius_scale": [True], "ay_bias": [True],
                         "cornering_scale": [True]})
    enc = OutputEncoder(spec(tmp_path, fd), est.outputs, est.valid, calibration=cal)
    nominal = OutputEncoder(spec(tmp_path, fd), est.outputs, est.valid)     # modes without one
    got, base = decode_all(enc.encode(0.0, ServiceStatus())), decode_all(
        nominal.encode(0.0, ServiceStatus()))
    for name, (quantity, i) in CALIBRATION_VALUES.items():
        value = np.ravel(learnt[quantity][0])[i]
        sig = next(s for m in EST.messages if bool(m.is_fd) == fd for s in m.signals
                   if s.name == name)
        assert got[name] == pytest.approx(value, abs=sig.scale / 2 + 1e-12), name
        assert base[name] == BY_NAME[quantity].nominal, name
    for name, quantity in CALIBRATION_FLAGS.items():
        assert got[name] == int(quantity in ("radius_scale", "ay_bias", "cornering_scale"))
        assert base[name] == 0
    assert enc.clipped == 0 and enc.nonfinite == 0       # the bounds are inside the DBC ranges
    # the values follow the calibration's arrays in place, every 10th cycle on classic CAN
    cal.values.yaw_rate_bias[0] = -0.02
    for cycle in range(1, 11):
        frames = enc.encode(cycle * 0.01, ServiceStatus())
        assert any(f.arbitration_id == (0x30A if fd else 0x30E) for f in frames) == (
            fd or cycle == 10)
    assert decode_all(frames)["YawRateBias"] == pytest.approx(-0.02)


def test_candump_log_decodes_with_the_cantools_command_line(tmp_path):
    """Frames written by python-can's candump logger; `python -m cantools decode` reads them."""
    log = tmp_path / "out.log"
    with can.Logger(str(log)) as logger:
        for fd in (False, True):
            est = sample_outputs()
            enc = OutputEncoder(spec(tmp_path, fd), est.outputs, est.valid)
            for cycle in range(3):
                for f in enc.encode(cycle * 0.01, ServiceStatus(overruns=2)):
                    f.channel = "can0"
                    logger.on_message_received(f)
    result = subprocess.run([sys.executable, "-m", "cantools", "decode", "--single-line",
                             str(ESTIMATOR_DBC)], stdin=log.open(), capture_output=True,
                            text=True, timeout=120, check=True)
    lines = [ln for ln in result.stdout.splitlines() if "::" in ln]
    assert len(lines) == 3 * 9 + 2 + 3           # the calibration's two at the first cycle
    assert sum("EST_ALL_FD(" in ln for ln in lines) == 3
    assert sum("EST_VELOCITY(" in ln for ln in lines) == 3
    for ln in lines:
        if "EST_VELOCITY(" in ln or "EST_ALL_FD(" in ln:
            vx = float(re.search(r"Vx: ([-\d.]+) m/s", ln).group(1))
            assert vx == pytest.approx(27.777, abs=0.005)
        if "EST_FY(" in ln or "EST_ALL_FD(" in ln:
            assert re.search(r"Fy_FR: 3990 N", ln)
        if "EST_STATUS(" in ln or "EST_ALL_FD(" in ln:
            assert "Overruns: 2" in ln and "Valid_Vx: 1" in ln


def test_output_dbc_problems_are_config_errors(tmp_path):
    bad = tmp_path / "bad.dbc"
    bad.write_text(ESTIMATOR_DBC.read_text().replace(" SG_ Overruns :", " SG_ Overrunz :", 1))
    path = write_config(tmp_path, {"outputs": {"dbc": str(bad)}})
    with pytest.raises(ConfigError, match=r"EST_STATUS: signal Overrunz has no source"):
        load_output_spec(read_yaml(path).section("outputs"))
    classic_only = tmp_path / "classic.dbc"
    text = ESTIMATOR_DBC.read_text()
    classic_only.write_text(text.replace('BA_ "VFrameFormat" BO_ 778 14;', ""))
    path = write_config(tmp_path, {"outputs": {"dbc": str(classic_only), "fd": True}})
    with pytest.raises(ConfigError, match="has no CAN FD messages") as err:
        load_output_spec(read_yaml(path).section("outputs"))
    assert err.value.file == str(classic_only)


@pytest.mark.parametrize("fd", [False, True])
def test_integer_packing_gives_the_bytes_cantools_gives(tmp_path, fd):
    """The encoder packs Intel integer signals itself; a DBC with other signals (Motorola,
    float, multiplexed) goes through cantools.encode.  Both give the same bytes."""
    est = sample_outputs()
    est.outputs.vx[0] = math.nan
    est.outputs.fx[0, 3] = 1e9
    fast = OutputEncoder(spec(tmp_path, fd), est.outputs, est.valid)
    slow = OutputEncoder(spec(tmp_path, fd), est.outputs, est.valid)
    assert all(f.fields is not None for f in fast._frames)
    for f in slow._frames:
        f.fields = None
    status = ServiceStatus(cycle_time_s=0.002, overruns=300, stale_inputs=0b1010101)
    for _ in range(3):
        a, b = fast.encode(1.0, status), slow.encode(1.0, status)
        assert [bytes(x.data) for x in a] == [bytes(y.data) for y in b]


@functools.cache
def shared_estimator():
    """One facade for every fuzzing example (its buffers are overwritten each time)."""
    return estimator()


ESTIMATE_COLUMNS = columns(CATALOGUE)
_values = st.one_of(st.floats(allow_nan=True, allow_infinity=True),
                    st.floats(-50, 50), st.sampled_from([0.0, -0.0, 1e300, -1e-300]))


@settings(max_examples=50, deadline=None)
@given(st.lists(_values, min_size=len(ESTIMATE_COLUMNS), max_size=len(ESTIMATE_COLUMNS)),
       st.lists(st.booleans(), min_size=len(OUTPUTS), max_size=len(OUTPUTS)),
       st.integers(0, 2**40), st.floats(allow_nan=True, allow_infinity=True))
def test_fuzz_any_estimate_encodes_to_a_decodable_in_range_or_invalid_frame(values, flags,
                                                                           count, cycle):
    est = shared_estimator()
    est.outputs.block[0, :] = values
    est.valid.block[0, :] = flags
    enc = OutputEncoder(FUZZ_SPEC, est.outputs, est.valid)
    status = ServiceStatus(cycle_time_s=cycle, overruns=count, late_cycles=count,
                           rejected_frames=count, send_errors=count, stale_inputs=count)
    for fd_frame in enc.encode(0.0, status):
        m = EST.get_message_by_frame_id(fd_frame.arbitration_id)
        raw = m.decode(bytes(fd_frame.data), scaling=False, decode_choices=False)
        for s in m.signals:
            if s.choices and raw[s.name] in s.choices:
                continue                           # the invalid pattern
            value = raw[s.name] * s.scale + s.offset
            assert s.minimum - 1e-9 <= value <= s.maximum + 1e-9, (s.name, value)
    names = [n for n, _ in OUTPUTS]
    SUFFIX = {attr: suffix for suffix, attr in ESTIMATE_FLAGS.items()}
    got = decode_all(enc.encode(0.0, status))
    for j, name in enumerate(names):
        cols = est.outputs.block[0, est.outputs.starts[j]:][:dict(OUTPUTS)[name]]
        flag = f"Valid_{SUFFIX[name]}"
        assert got[flag] == int(flags[j] and all(math.isfinite(c) for c in cols))


@pytest.mark.parametrize("fd", [False, True])
def test_frames_cross_a_real_python_can_bus(tmp_path, fd):
    est = sample_outputs()
    enc = OutputEncoder(spec(tmp_path, fd), est.outputs, est.valid)
    with can.Bus(interface="virtual", channel=f"edge-out-{fd}", fd=fd) as rx, \
            can.Bus(interface="virtual", channel=f"edge-out-{fd}", fd=fd) as tx:
        sent = enc.encode(5.0, ServiceStatus())
        for f in sent:
            tx.send(f)
        got = [rx.recv(timeout=1.0) for _ in sent]
    assert [(m.arbitration_id, m.is_fd, bytes(m.data)) for m in got] == \
        [(f.arbitration_id, f.is_fd, bytes(f.data)) for f in sent]
    values = decode_all(got)
    assert values["Vx"] == pytest.approx(27.777, abs=0.005)
    assert values["Fy_FR"] == pytest.approx(3990, abs=5)
