"""ATI Net F/T raw-data-transfer (RDT) messages: the byte layout both the driver and the emulator use.

The device listens on UDP port 49152. A request is 8 bytes, big-endian: uint16 header ``0x1234``,
uint16 command, uint32 sample count (0: until stopped). Each reply record is 36 bytes, big-endian:
uint32 RDT sequence (counts the records sent), uint32 F/T sequence (counts the device's samples),
uint32 status (0: healthy), then Fx, Fy, Fz, Tx, Ty, Tz as int32 counts; force = counts /
counts_per_force, torque = counts / counts_per_torque (the device's calibration, shown on its web page).
"""

from __future__ import annotations

import struct
from dataclasses import dataclass

import numpy as np

PORT = 49152
HEADER = 0x1234
STOP, START_STREAMING, SET_SOFTWARE_BIAS = 0x0000, 0x0002, 0x0042
REQUEST = struct.Struct(">HHI")
RECORD = struct.Struct(">III6i")


@dataclass(frozen=True)
class Record:
    rdt_sequence: int
    ft_sequence: int
    status: int
    counts: tuple[int, int, int, int, int, int]

    def wrench(self, counts_per_force: float, counts_per_torque: float) -> np.ndarray:
        """[6] in N and N m."""
        scale = np.array([counts_per_force] * 3 + [counts_per_torque] * 3)
        return np.asarray(self.counts, np.float64) / scale


def pack_request(command: int, samples: int = 0) -> bytes:
    return REQUEST.pack(HEADER, command, samples)


def unpack_request(data: bytes) -> tuple[int, int]:
    """(command, sample count); ValueError for anything but an RDT request."""
    if len(data) != REQUEST.size:
        raise ValueError(f"an RDT request has {REQUEST.size} bytes, got {len(data)}")
    header, command, samples = REQUEST.unpack(data)
    if header != HEADER:
        raise ValueError(f"an RDT request starts with 0x{HEADER:04x}, got 0x{header:04x}")
    return command, samples


def pack_record(record: Record) -> bytes:
    return RECORD.pack(record.rdt_sequence, record.ft_sequence, record.status, *record.counts)


def unpack_record(data: bytes) -> Record:
    """One record; ValueError for a datagram of another size."""
    if len(data) != RECORD.size:
        raise ValueError(f"an RDT record has {RECORD.size} bytes, got {len(data)}")
    rdt, ft, status, *counts = RECORD.unpack(data)
    return Record(rdt, ft, status, tuple(counts))
