"""sensor_msgs/LaserScan <-> the simulator's pseudo-LiDAR ranges.

The simulator's beams start at angle 0 (+x) and turn counter-clockwise over 2*pi, so
``angle_min = 0``, ``angle_increment = 2*pi / n`` and ``angle_max = angle_min + (n - 1) *
angle_increment`` (the last beam, not 2*pi). Ranges travel as float32 (the message type);
decoding returns float64 and recovers ``range_max`` as the decimal it was meant to be.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray
from sensor_msgs.msg import LaserScan
from std_msgs.msg import Header

from . import names
from .errors import MessageError
from .limits import MAX_SCAN_BEAMS, MAX_SCAN_RANGE_M
from .stamps import check_frame, from_stamp, to_stamp

FULL_TURN_TOLERANCE = 1e-4
"""Relative tolerance on ``n * angle_increment == 2*pi`` (the policy needs a full turn)."""


@dataclass(frozen=True, eq=False)
class ScanData:
    """One decoded scan: ranges (n,) in metres and the beam geometry."""

    ranges: NDArray[np.float64]
    angle_min: float
    angle_increment: float
    range_min_m: float
    range_max_m: float
    stamp_ns: int
    frame_id: str = names.BASE_FRAME
    scan_time_s: float = 0.0
    """The scan period (the sim's step period); 0 when the sender did not fill it."""


def f32_decimal(x: float) -> float:
    """The shortest decimal that rounds to float32 ``x`` (so 0.1 comes back as 0.1)."""
    return float(str(np.float32(x)))


def scan_to_msg(
    ranges: NDArray[np.float64],
    range_max_m: float,
    stamp_ns: int,
    *,
    angle_min: float = 0.0,
    range_min_m: float = 0.0,
    scan_time_s: float = 0.0,
    frame_id: str = names.BASE_FRAME,
) -> LaserScan:
    """A full-turn LaserScan of ``ranges`` (beam 0 at ``angle_min``)."""
    r = np.asarray(ranges, dtype=np.float64).ravel()
    if r.size == 0:
        raise MessageError("scan: no beams")
    inc = 2 * math.pi / r.size
    return LaserScan(
        header=Header(stamp=to_stamp(stamp_ns), frame_id=frame_id),
        angle_min=float(angle_min),
        angle_max=float(angle_min + (r.size - 1) * inc),
        angle_increment=float(inc),
        time_increment=0.0,
        scan_time=float(scan_time_s),
        range_min=float(range_min_m),
        range_max=float(range_max_m),
        ranges=r.astype(np.float32),
        intensities=[],
    )


def scan_from_msg(msg: LaserScan, frame_id: str | None = names.BASE_FRAME) -> ScanData:
    """Decode and check a scan: frame, a full turn of beams, no NaN, ranges >= 0.

    Per REP 117, +inf means no return (read as ``range_max``) and -inf too close (read as
    ``range_min``); NaN is an error.
    """
    check_frame("scan", msg.header.frame_id, frame_id)
    r = np.asarray(msg.ranges, dtype=np.float64)
    n = r.size
    if n == 0:
        raise MessageError("scan: ranges is empty")
    if n > MAX_SCAN_BEAMS:
        raise MessageError(f"scan: {n} beams, more than {MAX_SCAN_BEAMS}")
    rmax = f32_decimal(msg.range_max)
    rmin = f32_decimal(msg.range_min)
    if not 0 < rmax <= MAX_SCAN_RANGE_M:  # False for NaN too
        raise MessageError(
            f"scan: range_max must be > 0 and <= {MAX_SCAN_RANGE_M:g} m, got {msg.range_max}"
        )
    if not (math.isfinite(rmin) and 0 <= rmin <= rmax):
        raise MessageError(f"scan: range_min must be in [0, range_max], got {msg.range_min}")
    inc = float(msg.angle_increment)
    if not math.isfinite(inc) or abs(n * inc - 2 * math.pi) > FULL_TURN_TOLERANCE * 2 * math.pi:
        raise MessageError(
            f"scan: {n} beams x angle_increment {inc:g} must cover a full turn (2*pi)"
        )
    amin = float(msg.angle_min)
    if not math.isfinite(amin):
        raise MessageError("scan: angle_min is not finite")
    nan = int(np.isnan(r).sum())
    if nan:
        raise MessageError(f"scan: {nan} of {n} ranges are NaN")
    if (r[np.isfinite(r)] < 0).any():
        raise MessageError("scan: negative ranges")
    r = np.where(r == np.inf, rmax, r)
    r = np.where(r == -np.inf, rmin, r)
    scan_time = f32_decimal(msg.scan_time)
    if not (math.isfinite(scan_time) and scan_time >= 0):
        raise MessageError(f"scan: scan_time must be finite and >= 0, got {msg.scan_time}")
    return ScanData(
        ranges=r,
        angle_min=amin,
        angle_increment=inc,
        range_min_m=rmin,
        range_max_m=rmax,
        stamp_ns=from_stamp(msg.header.stamp),
        frame_id=msg.header.frame_id,
        scan_time_s=scan_time,
    )
