"""Reading a YAML config file: bytes, aliases, duplicate keys, what the path is.

Each case goes through the real loaders (service, vehicle, observer) or the command line and
checks the ``FILE: line N: PROBLEM`` a user gets (exit code 2), never a traceback.
"""

from __future__ import annotations

import subprocess
import sys
import time
import tracemalloc

import pytest

from estimator.errors import ConfigError
from estimator.service_config import DEFAULT_SERVICE, load_service_config
from estimator.vehicle_config import load_vehicle
from estimator.yamlfile import MAX_BYTES, read_yaml

VEHICLE_YAML = DEFAULT_SERVICE.parent / "vehicle.yaml"


def _error(fn, path) -> ConfigError:
    with pytest.raises(ConfigError) as err:
        fn(path)
    return err.value


def test_non_utf8_bytes_name_file_line_and_byte(tmp_path):
    text = VEHICLE_YAML.read_bytes()
    lines = text.split(b"\n")
    lines[4] = lines[4] + b"  # r\xe9sum\xe9 in Latin-1"
    path = tmp_path / "vehicle.yaml"
    path.write_bytes(b"\n".join(lines))
    e = _error(load_vehicle, path)
    assert (e.file, e.key) == (str(path), "line 5")
    assert "not UTF-8 text (byte 0xe9" in e.problem
    assert str(e).startswith(f"{path}: line 5: not UTF-8")


def test_non_utf8_service_yaml_exits_2_without_traceback(config_dir):
    path = config_dir / "service.yaml"
    path.write_bytes(path.read_bytes().replace(b"rate_hz", b"rate_hz\xff", 1))
    r = subprocess.run([sys.executable, "-m", "estimator", "check-config", str(path)],
                       capture_output=True, text=True, timeout=120)
    assert r.returncode == 2, r.stderr
    assert "Traceback" not in r.stderr and "UnicodeDecodeError" not in r.stderr
    assert f"{path}: line " in r.stderr and "not UTF-8 text (byte 0xff" in r.stderr


def _alias_bomb(levels: int = 9) -> str:
    lines = ["a0: &a0 [x, x, x, x, x, x, x, x, x]"]
    for k in range(1, levels):
        lines.append(f"a{k}: &a{k} [{', '.join([f'*a{k - 1}'] * 9)}]")
    return "\n".join(lines) + "\n"


def test_alias_bomb_under_a_typed_key_is_refused_quickly_and_small(config_dir):
    """9 levels of 9 aliases: 387 million values expanded; refused before it is built."""
    path = config_dir / "service.yaml"
    text = path.read_text()
    path.write_text(_alias_bomb() + text.replace("rate_hz: 100", "rate_hz: *a8", 1))
    tracemalloc.start()
    started = time.process_time()
    e = _error(load_service_config, path)
    cpu = time.process_time() - started
    _, peak = tracemalloc.get_traced_memory()
    tracemalloc.stop()
    assert (e.file, e.key) == (str(path), "")
    assert "aliases expand to more than 100000 values" in e.problem
    assert len(str(e)) < 300
    assert peak < 20e6, peak              # bytes; the expanded document would be gigabytes
    assert cpu < 30, cpu                  # a bound on the work, not a timing test (was 40 s)


def test_a_small_alias_under_a_typed_key_gives_a_short_message(config_dir):
    """An alias within the bound is allowed; a wrong value shown in a message is cut short."""
    path = config_dir / "vehicle.yaml"
    text = path.read_text()
    assert text.startswith("#") and "\nmass:" in text
    big = "big: &big [" + ", ".join(["123456789"] * 5000) + "]\n"
    path.write_text(text.replace("\nmass:", "\n" + big + "mass: *big\nold_mass:", 1))
    e = _error(load_service_config, config_dir / "service.yaml")
    assert e.key == "mass" and "must be a number" in e.problem
    assert len(str(e)) < 300


def test_aliases_within_the_bound_still_load(tmp_path):
    path = tmp_path / "x.yaml"
    path.write_text("base: &b {message: M, signal: S}\ncopy: *b\n")
    sec = read_yaml(path)
    assert sec.raw("copy") == {"message": "M", "signal": "S"}


@pytest.mark.parametrize("text, line", [
    ("a: 1\nb:\n  timeout: 0.05\n  timeout: 30\n", 4),
    ("a: 1\nb: {timeout: 0.05, timeout: 30}\n", 2),
])
def test_duplicate_key_is_an_error_naming_it(tmp_path, text, line):
    path = tmp_path / "x.yaml"
    path.write_text(text)
    e = _error(read_yaml, path)
    assert e.key == f"line {line}"
    assert "key 'timeout' given twice" in e.problem


def test_duplicate_key_in_the_shipped_service_config(config_dir):
    path = config_dir / "service.yaml"
    text = DEFAULT_SERVICE.read_text()
    assert "timeout: 0.05}" in text
    path.write_text(text.replace("timeout: 0.05}", "timeout: 0.05, timeout: 30}", 1))
    e = _error(load_service_config, path)
    assert e.file == str(path) and e.key.startswith("line ")
    assert "'timeout' given twice" in e.problem


def test_a_device_is_not_read(config_dir):
    """``vehicle: /dev/zero`` read until MemoryError before; now refused at once."""
    path = config_dir / "service.yaml"
    path.write_text(DEFAULT_SERVICE.read_text().replace("vehicle.yaml", "/dev/zero", 1))
    assert "/dev/zero" in path.read_text()
    tracemalloc.start()
    with pytest.raises(ConfigError) as err:
        load_service_config(path)
    _, peak = tracemalloc.get_traced_memory()
    tracemalloc.stop()
    # named at the service.yaml key that gave the path (estimator.service_config), before any read
    assert (err.value.file, err.value.key) == (str(path), "vehicle")
    assert err.value.problem == "not a regular file: /dev/zero"
    assert peak < 20e6


def test_a_directory_and_a_fifo_are_not_read(tmp_path):
    e = _error(read_yaml, tmp_path)
    assert "cannot read file" in e.problem or e.problem == "not a regular file"
    import os

    fifo = tmp_path / "fifo.yaml"
    os.mkfifo(fifo)
    fd = os.open(fifo, os.O_RDWR | os.O_NONBLOCK)   # a writer, so that opening cannot block
    try:
        assert _error(read_yaml, fifo).problem == "not a regular file"
    finally:
        os.close(fd)


def test_a_file_too_large_is_refused(tmp_path):
    path = tmp_path / "big.yaml"
    path.write_text("a: 1\n" + "#" * MAX_BYTES + "\n")
    e = _error(read_yaml, path)
    assert "file too large" in e.problem and str(MAX_BYTES) in e.problem


def test_nesting_too_deep_is_an_error_not_a_traceback(tmp_path):
    path = tmp_path / "deep.yaml"
    path.write_text("a: " + "[" * 50_000 + "]" * 50_000 + "\n")
    e = _error(read_yaml, path)
    assert e.file == str(path) and "not valid YAML" in e.problem


def test_front_rear_pairs_expand_to_wheel_order_and_name_the_bad_key(tmp_path):
    """``{front, rear}`` becomes [FL, FR, RL, RR], read-only; the vehicle and the plant file
    read their axle pairs through it, so one bad value names its dotted key in either."""
    path = tmp_path / "pairs.yaml"
    path.write_text("stiffness: {front: 2.0, rear: 3.0}\nbad: {front: 1.0, rear: 0.0}\n"
                    "extra: {front: 1.0, rear: 1.0, middle: 1.0}\n")
    sec = read_yaml(path)
    pair = sec.front_rear("stiffness", unit="N")
    assert pair.tolist() == [2.0, 2.0, 3.0, 3.0] and not pair.flags.writeable
    with pytest.raises(ConfigError) as err:
        sec.front_rear("bad")
    assert err.value.key == "bad.rear" and "must be > 0" in err.value.problem
    with pytest.raises(ConfigError) as err:
        sec.front_rear("extra")
    assert err.value.key == "extra.middle" and err.value.problem == "unknown key"
