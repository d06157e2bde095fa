"""Fault injection on the plant's transmit side, set in the run config.

Per input frame, independently, with the probabilities of
:class:`harness.config.FaultConfig` (``[can.faults]``):

``drop``           the frame is not sent;
``delay``          the frame is sent ``delay_s`` later (its counter unchanged);
``duplicate``      the frame is sent twice (the copy is a repeated counter);
``bad_crc``        an extra copy with a corrupted CRC byte is sent first;
``bad_dlc``        an extra copy cut to 7 data bytes is sent first;
``stale_counter``  the previous frame of that ID is re-sent after it (stale);
``out_of_range``   an extra copy with one value beyond its declared range
                   is sent first, with a valid CRC and the counter 8 ahead
                   (stale for the receiver): the range check comes first,
                   so it is what rejects the copy;
``nonfinite``      one value of the frame itself is sent as "not available"
                   (the NaN sentinel): a valid frame the controller must
                   reject as a non-finite input.

Per control cycle, ``garbage_per_cycle`` (mean of a Poisson draw) random
frames with random 11-bit IDs (never the flight computer's own IDs), random
DLC 0..8 and random bytes.

Every injected fault is counted in :class:`FaultCounts`, so a test can compare
the node's rejection counters with what was actually injected. A seeded
generator makes a run's faults reproducible.
"""

from __future__ import annotations

import math
import random
from dataclasses import asdict, dataclass
from typing import Any

from harness.config import FAULT_PROBABILITIES as PROBABILITIES
from harness.config import FaultConfig
from harness.errors import FaultConfigError

__all__ = ["PROBABILITIES", "FaultConfig", "FaultConfigError", "FaultCounts", "FaultInjector"]

@dataclass
class FaultCounts:
    """What was injected (frames, not cycles)."""

    dropped: int = 0
    delayed: int = 0
    duplicated: int = 0
    bad_crc: int = 0
    bad_dlc: int = 0
    stale_counter: int = 0
    out_of_range: int = 0
    nonfinite: int = 0
    garbage: int = 0

    def as_dict(self) -> dict[str, Any]:
        return asdict(self)


class FaultInjector:
    """Decides, frame by frame, what the plant actually puts on the bus."""

    def __init__(self, cfg: FaultConfig, exclude_ids: set[int]) -> None:
        self.cfg = cfg
        self.rng = random.Random(cfg.seed)
        self.counts = FaultCounts()
        self._exclude = set(exclude_ids)

    def hit(self, name: str) -> bool:
        p = float(getattr(self.cfg, name))
        return p > 0.0 and self.rng.random() < p

    def n_garbage(self) -> int:
        lam = self.cfg.garbage_per_cycle
        if lam <= 0.0:
            return 0
        # Knuth's Poisson draw; lam is bounded (<= 1000) so the loop is too.
        if lam > 30.0:
            return max(0, int(round(self.rng.gauss(lam, math.sqrt(lam)))))
        limit, k, p = math.exp(-lam), 0, 1.0
        while True:
            p *= self.rng.random()
            if p <= limit:
                return k
            k += 1

    def garbage_frame(self) -> tuple[int, bytes]:
        while True:
            fid = self.rng.randrange(0, 0x800)
            if fid not in self._exclude:
                break
        dlc = self.rng.randrange(0, 9)
        data = bytes(self.rng.randrange(0, 256) for _ in range(dlc))
        self.counts.garbage += 1
        return fid, data
