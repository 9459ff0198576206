"""Binary number arrays for batch script functions (docs/protocol.md, Instances and batches).

CoppeliaSim's ``sim.packDoubleTable`` / ``sim.packFloatTable`` convention: a CBOR byte string of
little-endian float64 (resp. float32) values, back to back. A batch of N instances is one such
string instead of a CBOR list of N numbers: 8 bytes per value instead of 9, and decoded by numpy
in one call instead of N Python objects. The batch functions send and accept float64 (the
single-instance functions send CBOR doubles, so a batch reproduces them bit for bit); a CBOR list
of numbers is accepted too, for clients that cannot pack.
"""
from __future__ import annotations

from typing import Any

import numpy as np

from .engines.base import EngineError


def pack_doubles(values: np.ndarray) -> bytes:
    """``sim.packDoubleTable``: little-endian float64 bytes, row-major."""
    return np.ascontiguousarray(values, dtype="<f8").tobytes()


def unpack_doubles(value: Any, count: int, what: str) -> np.ndarray:
    """``count`` finite numbers from packed float64 bytes or a list; EngineError names the
    expected count (and the byte length) and the first bad value, so the client can fix it."""
    if isinstance(value, (bytes, bytearray, memoryview)):
        raw = bytes(value)
        if len(raw) != 8 * count:
            got = f"{len(raw)} bytes" + (f" ({len(raw) // 8} values)" if len(raw) % 8 == 0 else "")
            raise EngineError(f"{what}: expected {count} values ({8 * count} bytes of "
                              f"little-endian float64, sim.packDoubleTable), got {got}.")
        arr = np.frombuffer(raw, dtype="<f8").astype(np.float64)
    elif isinstance(value, (list, tuple)):
        if len(value) != count:
            raise EngineError(f"{what}: expected {count} values, got {len(value)}.")
        if any(isinstance(v, bool) or not isinstance(v, (int, float)) for v in value):
            raise EngineError(f"{what}: every value must be a number.")
        arr = np.array([float(v) for v in value], dtype=np.float64)
    else:
        raise EngineError(f"{what}: expected {count} values as packed float64 bytes "
                          f"(sim.packDoubleTable) or a list, got {type(value).__name__}.")
    bad = np.flatnonzero(~np.isfinite(arr))
    if bad.size:
        k = int(bad[0])
        raise EngineError(f"{what}: value {k} is {float(arr[k])!r}: every value must be a finite "
                          f"number ({bad.size} are not).")
    return arr


def instance_indices(value: Any, n: int, what: str) -> np.ndarray:
    """Which instances: a list of indices in 0…n-1 (no repeats), or a mask of n bytes (nonzero =
    selected; ``bytes(np_bool_array)``); None selects all. Ascending order either way."""
    if value is None:
        return np.arange(n)
    if isinstance(value, (bytes, bytearray, memoryview)):
        raw = bytes(value)
        if len(raw) != n:
            raise EngineError(f"{what}: a mask must have one byte per instance: expected {n} "
                              f"bytes, got {len(raw)}.")
        return np.flatnonzero(np.frombuffer(raw, dtype=np.uint8))
    if isinstance(value, (list, tuple)):
        out = []
        for v in value:
            if isinstance(v, float) and v.is_integer():
                v = int(v)
            if isinstance(v, bool) or not isinstance(v, int):
                raise EngineError(f"{what}: instance indices must be integers, got {v!r}.")
            if not 0 <= v < n:
                raise EngineError(f"{what}: instance index {v} out of range: this scene has {n} "
                                  f"instances (0…{n - 1}).")
            out.append(v)
        if len(set(out)) != len(out):
            raise EngineError(f"{what}: an instance index appears twice.")
        return np.array(sorted(out), dtype=np.int64)
    raise EngineError(f"{what}: expected a list of instance indices (0…{n - 1}) or a mask of "
                      f"{n} bytes, got {type(value).__name__}.")

