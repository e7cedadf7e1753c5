"""The binary chunk frame of WS /api/v1/stream (``"format": "binary"``), encoder and decoder.

One websocket binary message per chunk. Everything little-endian::

    offset  size  field
    0       4     magic  b"FXCH"
    4       1     version (1)
    5       1     dtype of the arrays: 1 = float64 (IEEE 754 binary64)
    6       2     signal count S                       (uint16)
    8       4     offset: index of the chunk's first sample in the run (uint32)
    12      4     sample count N of the chunk          (uint32)
    16      2     byte length I of the run id          (uint16)
    18      2     byte length L of the signal names    (uint16)
    20      I     run id as JSON text, UTF-8 (``"a"`` or ``7``: string or integer as sent)
    20+I    L     signal names, ASCII, comma-separated, in the order of the arrays
    ...     0-7   zero padding to a multiple of 8 bytes (so the arrays are 8-byte aligned)
    H       8*N*S S arrays of N float64, one per signal, in the order of the names

float64, not float32: the decoded samples are the simulator's, bit for bit, like the JSON
chunks (a float32 tip angle would lose ~1e-8 rad, visible in the error plot of a settled run;
the saving would be half of ~7 KB per chunk). Non-finite samples of a diverged run are NaN
here (JSON has null). The names travel with every chunk (~70 bytes) so a decoder never needs
to know the server's signal order, and new signals cannot shift old ones.
"""

from __future__ import annotations

import struct
from dataclasses import dataclass

import numpy as np
import orjson

__all__ = ["DTYPE_FLOAT64", "HEADER", "MAGIC", "VERSION", "Chunk", "decode_chunk", "encode_chunk",
           "run_frames"]

MAGIC = b"FXCH"
VERSION = 1
DTYPE_FLOAT64 = 1
HEADER = struct.Struct("<4sBBHIIHH")  # the fixed 20 bytes before the id and the names
_LE_F8 = np.dtype("<f8")


@dataclass(frozen=True)
class Chunk:
    """One decoded chunk frame.

    Attributes
    ----------
    id : str or int
        The run id, as the client sent it.
    offset : int
        Index of the chunk's first sample in the run.
    signals : dict of str to ndarray
        One float64 array of the chunk's samples per signal, in frame order (SI units of
        SPEC 4: s, rad, V, N m).
    """

    id: str | int
    offset: int
    signals: dict[str, np.ndarray]


def encode_chunk(run_id: str | int, offset: int, names: tuple[str, ...] | list[str],
                 arrays: np.ndarray) -> bytes:
    """The binary frame of one chunk: ``arrays`` is (S, N), rows in the order of ``names``."""
    a = np.ascontiguousarray(arrays, dtype=_LE_F8)
    if a.ndim != 2 or a.shape[0] != len(names):
        raise ValueError(f"arrays must be (len(names), N), got {a.shape} for {len(names)} names")
    rid = orjson.dumps(run_id)
    nm = ",".join(names).encode("ascii")
    head = HEADER.pack(MAGIC, VERSION, DTYPE_FLOAT64, len(names), offset, a.shape[1], len(rid), len(nm))
    pre = head + rid + nm
    return pre + b"\0" * (-len(pre) % 8) + a.tobytes()


def decode_chunk(data: bytes | bytearray | memoryview) -> Chunk:
    """Parse a frame made by `encode_chunk`. Raises ValueError on anything malformed."""
    buf = memoryview(data)
    if len(buf) < HEADER.size:
        raise ValueError(f"frame: {len(buf)} bytes, shorter than the {HEADER.size}-byte header")
    magic, ver, dtype, s, offset, n, ilen, nlen = HEADER.unpack_from(buf)
    if magic != MAGIC:
        raise ValueError(f"frame: bad magic {bytes(magic)!r}")
    if ver != VERSION or dtype != DTYPE_FLOAT64:
        raise ValueError(f"frame: version {ver} dtype {dtype} not understood")
    pos = HEADER.size
    rid = orjson.loads(bytes(buf[pos : pos + ilen]))
    names = bytes(buf[pos + ilen : pos + ilen + nlen]).decode("ascii").split(",") if s else []
    if len(names) != s:
        raise ValueError(f"frame: {len(names)} names for {s} signals")
    start = pos + ilen + nlen
    start += -start % 8
    if len(buf) != start + 8 * n * s:
        raise ValueError(f"frame: {len(buf)} bytes, expected {start + 8 * n * s}")
    arr = np.frombuffer(buf, dtype=_LE_F8, count=n * s, offset=start).reshape(s, n)
    return Chunk(rid, offset, {name: arr[i] for i, name in enumerate(names)})


def run_frames(run_id: str | int, names: tuple[str, ...], signals: np.ndarray, chunk: int) -> list[bytes]:
    """Every chunk frame of a run whose signals are (S, n)."""
    n = signals.shape[1]
    return [encode_chunk(run_id, off, names, signals[:, off : off + chunk]) for off in range(0, n, chunk)]

