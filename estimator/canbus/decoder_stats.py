"""The input decoder's counters: frames by outcome and rejections by reason and by where
they were found (:class:`DecoderStats`), and :func:`format_rejections` for logs and summaries.
The reasons are :data:`estimator.signals.REJECT_REASONS` (estimator/canbus/decoder.py says what
each means)."""

from __future__ import annotations

from dataclasses import dataclass, field, fields

from estimator.signals import REJECT_REASONS


@dataclass
class DecoderStats:
    """Frame counters since start: ``frames == unmapped + accepted + rejected + late``."""

    frames: int = 0
    unmapped: int = 0
    accepted: int = 0
    late: int = 0
    """Mapped frames read too late to matter (module docstring); not a rejection."""
    length: int = 0
    checksum: int = 0
    counter: int = 0
    range: int = 0
    nonfinite: int = 0
    decode: int = 0
    qualifier: int = 0
    direction: int = 0
    rejections_by_signal: dict[tuple[str, str], int] = field(default_factory=dict)
    """(reason, "MESSAGE.SIGNAL" or "MESSAGE") -> frames; per reason they sum to its count."""

    @property
    def rejected(self) -> int:
        return (self.length + self.checksum + self.counter + self.range + self.nonfinite
                + self.decode + self.qualifier + self.direction)

    def as_dict(self) -> dict[str, int]:
        """The counters (not :attr:`rejections_by_signal`) and ``rejected``."""
        d = {f.name: getattr(self, f.name) for f in fields(self)
             if f.name != "rejections_by_signal"}
        d["rejected"] = self.rejected
        return d


REASONS = REJECT_REASONS
"""The reasons above, in the order status lines list them (:mod:`estimator.signals`)."""


def format_rejections(stats: DecoderStats, limit: int = 8) -> str:
    """Rejected frames by reason and by message/signal, most first, e.g.
    ``range: STEERING.SteerAngle 495, checksum: IMU_RATES 3``; ``limit`` entries at most
    (``... N more`` after them); "" when nothing was rejected."""
    items = sorted(stats.rejections_by_signal.items(), key=lambda kv: (-kv[1], kv[0]))
    parts = [f"{reason}: {where} {n}" for (reason, where), n in items[:limit]]
    if len(items) > limit:
        parts.append(f"... {len(items) - limit} more")
    return ", ".join(parts)
