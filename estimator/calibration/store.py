"""The self-calibration persisted across restarts: one small JSON file (the daemon's one
vehicle, n = 1), written atomically, read back only when it is whole and still fits.

The file (:data:`FILE_NAME` in the state directory), format :data:`FORMAT` version
:data:`VERSION`::

    {"format": "vse4wid-calibration", "version": 1,
     "saved_at": "2026-12-22T08:29:34.120+00:00",   # UTC, when this file was written
     "since": "2026-12-20T17:02:11.455+00:00",      # when learning started from nominal
     "vehicle": {"file": "/etc/estimator/vehicle.yaml", "fingerprint": "sha256:..."},
     "observer": {"mode": "fused", "dt": 0.01},
     "quantities": {"radius_scale": {"unit": "-", "value": [1.0012, ...], "valid": true},
                    "ax_bias": {"unit": "m/s^2", "value": 0.031, "valid": false}, ...}}

``value`` is a number per vehicle, a list front/rear per axle or FL..RR per wheel, in the
schema's units (estimator.calibration.schema).  The timestamps are the wall clock's (a vehicle
computer without a real-time clock may start in 1970): shown, never used for a decision.

**Fingerprint** (:func:`fingerprint`): a SHA-256 of the *parsed* vehicle parameters (every field
of ``VehicleParams`` but its ``source``, floats by ``repr``), not of the file's bytes.  Every
learnt value is relative to those parameters (radius_scale to R_eff, mass_scale to the mass,
cornering_scale to C_alpha, the biases to a chain built on all of them), so any change of one
makes the stored calibration meaningless, while a comment, a reformatting or a move of the
file changes nothing the estimator uses and keeps it.  An upgrade that adds a vehicle
parameter changes the fingerprint too (the calibration is learnt again).

**Reading** (:func:`load`): None when there is no file; a file that is not whole (truncated, not
UTF-8 or JSON, over :data:`MAX_BYTES`), of another format or version, or with a quantity missing,
unknown, in another unit, of the wrong size, not finite or outside the schema's bounds raises
:class:`Unusable` saying why; none of it is ever partly used.  Whether the vehicle still matches
is the caller's question (:meth:`Stored.matches`).

**Writing** (:func:`write_atomic`): the bytes go to a temporary file in the same directory
(:data:`TEMP_NAME`), flushed and fsync'ed, then ``os.replace`` puts it in place and the directory
is fsync'ed: a reader (or a restart after a power cut) sees the old file or the new one, never
part of one.  A failed write removes the temporary file and leaves the old file as it was.
"""

from __future__ import annotations

import contextlib
import dataclasses
import hashlib
import json
import math
import os
from dataclasses import dataclass
from datetime import UTC, datetime
from pathlib import Path

import numpy as np

from estimator.calibration.schema import QUANTITIES

FORMAT = "vse4wid-calibration"
VERSION = 1
FILE_NAME = "calibration.json"
TEMP_NAME = ".calibration.json.tmp"
"""The temporary file of a write; one writer per directory (estimator.calibration.lock)."""
MAX_BYTES = 64 * 1024
"""Largest file read (a whole one is about 1 kB)."""


class Unusable(ValueError):
    """The stored file cannot be used; ``str()`` says why."""


@dataclass(frozen=True)
class Stored:
    """A stored calibration as read: values shaped as SelfCalibration.snapshot() (n = 1)."""

    path: Path
    values: dict[str, np.ndarray]     # (1,) per vehicle, (1, width) per axle or wheel
    valid: dict[str, np.ndarray]      # (1,) bool
    saved_at: str
    since: str
    vehicle_file: str
    fingerprint: str
    mode: str
    dt: float

    def matches(self, vehicle) -> bool:
        """True when it was learnt on vehicle parameters equal to ``vehicle``'s."""
        return self.fingerprint == fingerprint(vehicle)

    def n_valid(self) -> int:
        return sum(bool(v[0]) for v in self.valid.values())


def fingerprint(vehicle) -> str:
    """``sha256:<hex>`` of the parsed parameters of ``vehicle`` (VehicleParams; module doc)."""
    fields = {}
    for f in dataclasses.fields(vehicle):
        if f.name == "source":
            continue
        v = getattr(vehicle, f.name)
        fields[f.name] = [repr(float(x)) for x in np.ravel(v)] if isinstance(v, np.ndarray) \
            else repr(v)
    text = json.dumps(fields, sort_keys=True, separators=(",", ":"))
    return "sha256:" + hashlib.sha256(text.encode()).hexdigest()


def now_text() -> str:
    """The wall clock now, UTC, as the file writes it."""
    return datetime.now(UTC).isoformat(timespec="milliseconds")


def encode(values: dict[str, np.ndarray], valid: dict[str, np.ndarray], *, vehicle_file: str,
           vehicle_fingerprint: str, mode: str, dt: float, since: str, saved_at: str) -> bytes:
    """The file's bytes for vehicle 0 of a snapshot (SelfCalibration.snapshot() and
    valid_snapshot()), learnt on the vehicle parameters of :func:`fingerprint`
    ``vehicle_fingerprint`` read from ``vehicle_file``.  One line of JSON (the C encoder: about
    30 us; ``estimator calibration show`` prints it readably)."""
    quantities = {}
    for q in QUANTITIES:
        quantities[q.name] = {"unit": q.unit,
                              "value": np.asarray(values[q.name], dtype=float)[0].tolist(),
                              "valid": bool(np.asarray(valid[q.name])[0])}
    doc = {"format": FORMAT, "version": VERSION, "saved_at": saved_at, "since": since,
           "vehicle": {"file": vehicle_file, "fingerprint": vehicle_fingerprint},
           "observer": {"mode": mode, "dt": float(dt)}, "quantities": quantities}
    return (json.dumps(doc) + "\n").encode()


def write_atomic(path: Path, data: bytes) -> None:
    """Write ``data`` to ``path`` atomically (module doc); OSError when it cannot."""
    path = Path(path)
    tmp = path.with_name(TEMP_NAME)
    fd = os.open(tmp, os.O_WRONLY | os.O_CREAT | os.O_TRUNC | os.O_CLOEXEC, 0o644)
    try:
        with os.fdopen(fd, "wb") as f:
            f.write(data)
            f.flush()
            os.fsync(f.fileno())
        os.replace(tmp, path)
    except BaseException:
        with contextlib.suppress(OSError):
            os.unlink(tmp)
        raise
    fsync_dir(path.parent)


def remove(path: Path) -> bool:
    """Delete the stored file (and a leftover temporary one); True when there was one."""
    path = Path(path)
    with contextlib.suppress(FileNotFoundError):
        os.unlink(path.with_name(TEMP_NAME))
    try:
        os.unlink(path)
    except FileNotFoundError:
        return False
    fsync_dir(path.parent)
    return True


def fsync_dir(directory: Path) -> None:
    """Make a rename or unlink in ``directory`` durable."""
    fd = os.open(directory, os.O_RDONLY | os.O_DIRECTORY | os.O_CLOEXEC)
    try:
        os.fsync(fd)
    finally:
        os.close(fd)


def load(path: Path) -> Stored | None:
    """The stored calibration at ``path``, None when there is no file; :class:`Unusable`
    (why) when it cannot be used, OSError when it cannot be read."""
    path = Path(path)
    try:
        with open(path, "rb") as f:
            data = f.read(MAX_BYTES + 1)
    except FileNotFoundError:
        return None
    if len(data) > MAX_BYTES:
        raise Unusable(f"larger than {MAX_BYTES} bytes")
    try:
        doc = json.loads(data.decode("utf-8"))
    except UnicodeDecodeError:
        raise Unusable("not UTF-8 text") from None
    except json.JSONDecodeError as exc:
        raise Unusable(f"not JSON (truncated or damaged?): {exc}") from None
    if not isinstance(doc, dict) or doc.get("format") != FORMAT:
        raise Unusable(f"not a {FORMAT} file")
    if doc.get("version") != VERSION:
        raise Unusable(f"format version {doc.get('version')!r}; this estimator reads "
                       f"version {VERSION}")
    vehicle, observer = _mapping(doc, "vehicle"), _mapping(doc, "observer")
    values, valid = _quantities(_mapping(doc, "quantities"))
    dt = observer.get("dt")
    return Stored(path=path, values=values, valid=valid, saved_at=_text(doc, "saved_at"),
                  since=_text(doc, "since"), vehicle_file=_text(vehicle, "file"),
                  fingerprint=_text(vehicle, "fingerprint"), mode=_text(observer, "mode"),
                  dt=float(dt) if _number(dt) else math.nan)


def _quantities(doc: dict) -> tuple[dict, dict]:
    names = {q.name for q in QUANTITIES}
    unknown = sorted(set(doc) - names)
    if unknown:
        raise Unusable(f"quantities: unknown {', '.join(map(str, unknown))}")
    values, valid = {}, {}
    for q in QUANTITIES:
        if q.name not in doc:
            raise Unusable(f"quantities.{q.name}: missing")
        entry = doc[q.name]
        if not isinstance(entry, dict):
            raise Unusable(f"quantities.{q.name}: not a mapping")
        if entry.get("unit") != q.unit:
            raise Unusable(f"quantities.{q.name}.unit: {entry.get('unit')!r}, not {q.unit!r}")
        raw = entry.get("value")
        items = [raw] if q.width == 1 else raw
        if not isinstance(items, list) or len(items) != q.width:
            raise Unusable(f"quantities.{q.name}.value: must be "
                           + ("a number" if q.width == 1 else f"a list of {q.width} numbers"))
        for x in items:
            if not _number(x):
                raise Unusable(f"quantities.{q.name}.value: {x!r} is not a finite number")
            if not q.lo <= x <= q.hi:
                raise Unusable(f"quantities.{q.name}.value: {x!r} is outside "
                               f"[{q.lo:g}, {q.hi:g}]")
        if not isinstance(entry.get("valid"), bool):
            raise Unusable(f"quantities.{q.name}.valid: must be true or false")
        arr = np.array(items, dtype=float)
        values[q.name] = arr[:1] if q.width == 1 else arr[None, :]
        valid[q.name] = np.array([entry["valid"]])
    return values, valid


def _number(x) -> bool:
    return isinstance(x, (int, float)) and not isinstance(x, bool) and math.isfinite(x)


def _mapping(doc: dict, key: str) -> dict:
    value = doc.get(key)
    if not isinstance(value, dict):
        raise Unusable(f"{key}: missing or not a mapping")
    return value


def _text(doc: dict, key: str) -> str:
    value = doc.get(key)
    if not isinstance(value, str):
        raise Unusable(f"{key}: missing or not a string")
    return value
