"""Rerun recordings read back for the tests: each series with its timelines, each static component."""

from __future__ import annotations

import warnings
from pathlib import Path
from typing import Any

import numpy as np
from rerun.chunk import RrdReader

#: a recorded time, s, is a whole number of ns
NANOSECOND = 1e-9


def packed(colour: tuple[int, int, int]) -> int:
    """An opaque RGB colour as Rerun stores it: 0xRRGGBBAA."""
    red, green, blue = colour
    return (red << 24) | (green << 16) | (blue << 8) | 0xFF


def recorded(
    path: Path,
) -> tuple[dict[str, tuple[np.ndarray, dict[str, np.ndarray]]], dict[str, dict[str, Any]]]:
    """A recording's series (entity -> values and each timeline's times, s) and its static
    components (entity -> component -> value)."""
    series: dict[str, tuple[np.ndarray, dict[str, np.ndarray]]] = {}
    static: dict[str, dict[str, Any]] = {}
    with warnings.catch_warnings():
        warnings.simplefilter("error")  # a file without its footer (not closed) is an error here
        chunks = list(RrdReader(path).stream())
    for chunk in chunks:
        batch = chunk.to_record_batch()
        columns = [name for name in batch.schema.names if name != "rerun.controls.RowId"]
        if chunk.is_static:
            for name in columns:
                static.setdefault(chunk.entity_path, {})[name] = batch.column(name).to_pylist()[0]
            continue
        values = np.concatenate(batch.column("Scalars:scalars").to_numpy(zero_copy_only=False))
        times = {
            name: batch.column(name).to_numpy().astype("timedelta64[ns]").astype(np.int64) * NANOSECOND
            for name in columns
            if name != "Scalars:scalars"
        }
        assert chunk.entity_path not in series, chunk.entity_path  # one chunk per series here
        series[chunk.entity_path] = (values, times)
    return series, static
