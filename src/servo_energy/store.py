"""A sweep's output folder: each point written atomically as it finishes, so a sweep can resume.

Layout of ``DIR``::

    points/NNN_<label>.json    one point's record, with the scenario's digest
    traces/NNN_<label>.npz     its traces (time and every recorded signal, SI)
    result.json, points.csv    the whole sweep, written when every point is done

Every file is written to a temporary name and renamed into place: a file is
complete or absent, never half-written.  A point belongs to a scenario by the
digest of everything that decides its result (plant, motion, sweep, settings).
"""

from __future__ import annotations

import csv
import hashlib
import json
import math
import sys
import zipfile
from dataclasses import asdict, fields
from pathlib import Path
from typing import Any

import numpy as np

from .atomic import write_atomically
from .cosim import Trace
from .scenario import Scenario, SweepPoint
from .sweep import PointResult, SweepResult

__all__ = ["PointStore", "scenario_digest"]


def scenario_digest(scenario: Scenario) -> str:
    """A fingerprint of everything that decides the points' results."""
    content = {
        "plant": asdict(scenario.plant),
        "profile": scenario.profile,
        "distance": scenario.distance,
        "vary": scenario.vary,
        "values": scenario.values,
        "round_trips": scenario.round_trips,
        "dwell": scenario.dwell,
        "T": scenario.duration,
        "t1_ratio": scenario.t1_ratio,
        "step": scenario.step,
        "parameters": dict(scenario.parameters),
    }
    return hashlib.sha256(json.dumps(content, sort_keys=True).encode()).hexdigest()[:16]


class PointStore:
    """The output folder of one scenario's sweep."""

    def __init__(self, folder: Path, scenario: Scenario) -> None:
        self.folder, self.scenario = folder, scenario
        self.digest = scenario_digest(scenario)

    def open(self, resume: bool) -> None:
        """Create the folder; without ``resume``, forget points of earlier runs."""
        for sub in ("points", "traces"):
            (self.folder / sub).mkdir(parents=True, exist_ok=True)
        if not resume:
            for old in [*(self.folder / "points").glob("*.json"), *(self.folder / "traces").glob("*.npz")]:
                old.unlink()
            for summary in ("result.json", "points.csv"):
                (self.folder / summary).unlink(missing_ok=True)

    def _name(self, point: SweepPoint) -> str:
        return f"{point.index:03d}_{point.label}"

    def save(self, result: PointResult) -> None:
        """Write one finished point (traces first, then its record)."""
        name = self._name(result.point)
        arrays = {"time": result.trace.time, **result.trace.signals}

        def traces(path: Path) -> None:
            with path.open("wb") as handle:
                np.savez_compressed(handle, **arrays)  # type: ignore[arg-type]

        write_atomically(self.folder / "traces" / f"{name}.npz", traces)
        record = {"digest": self.digest, "label": result.point.label, **result.record()}
        write_atomically(
            self.folder / "points" / f"{name}.json",
            lambda path: path.write_text(json.dumps(record, indent=2) + "\n"),
        )

    def completed(self) -> dict[int, PointResult]:
        """The points of this scenario already in the folder, by index."""
        found: dict[int, PointResult] = {}
        for point in self.scenario.points():
            name = self._name(point)
            record_path = self.folder / "points" / f"{name}.json"
            trace_path = self.folder / "traces" / f"{name}.npz"
            if not (record_path.is_file() and trace_path.is_file()):
                continue
            try:
                record = json.loads(record_path.read_text())
                if record.get("digest") != self.digest:
                    continue
                with np.load(trace_path) as data:
                    signals = {k: data[k] for k in data.files if k != "time"}
                    trace = Trace(time=data["time"], signals=signals)
                result = _result(point, record, trace)
            except (OSError, ValueError, KeyError, TypeError, EOFError, zipfile.BadZipFile) as error:
                print(
                    f"servo-energy: {record_path.name}: damaged ({type(error).__name__}); recomputing it",
                    file=sys.stderr,
                )
                continue
            found[point.index] = result
        return found

    def finish(self, result: SweepResult) -> None:
        """Write ``result.json`` and ``points.csv`` for the complete sweep."""
        record = result.record()
        write_atomically(
            self.folder / "result.json", lambda path: path.write_text(json.dumps(record, indent=2) + "\n")
        )

        def table(path: Path) -> None:
            with path.open("w", newline="") as handle:
                writer = csv.DictWriter(handle, fieldnames=list(record["points"][0]))
                writer.writeheader()
                writer.writerows(record["points"])

        write_atomically(self.folder / "points.csv", table)


def _result(point: SweepPoint, record: dict[str, Any], trace: Trace) -> PointResult:
    """The :class:`PointResult` a point's record was written from (its numbers by field name)."""
    numbers = {f.name: float(record[f.name]) for f in fields(PointResult) if f.name not in ("point", "trace")}
    if not all(math.isfinite(x) for x in numbers.values()):
        raise ValueError("a stored energy is not finite")
    return PointResult(point=point, trace=trace, **numbers)
