"""Reading our TOML files (plant records, scenarios) with one-line errors naming file, key and value."""

from __future__ import annotations

import math
import tomllib
from collections.abc import Callable, Mapping
from pathlib import Path
from typing import Any

from .errors import RecordError

__all__ = ["checked", "efficiency_refusal", "named_record", "number", "read_toml", "refuse_unknown"]


def read_toml(path: str | Path, error: type[RecordError]) -> dict[str, Any]:
    """Parse ``path``; a missing or invalid file raises ``error`` naming it."""
    where = str(path)
    try:
        text = Path(path).read_text(encoding="utf-8")
    except OSError as exc:
        raise error(where, "file", where, f"cannot be read ({exc.strerror})") from None
    except UnicodeDecodeError as exc:
        raise error(where, "file", where, f"is not UTF-8 text (byte {exc.start})") from None
    try:
        return tomllib.loads(text)
    except tomllib.TOMLDecodeError as exc:
        raise error(where, "file", where, f"is not valid TOML ({exc})") from None


def refuse_unknown(
    table: Mapping[str, Any], allowed: set[str], where: str, prefix: str, error: type[RecordError]
) -> None:
    """Raise ``error`` for the first key of ``table`` not in ``allowed``."""
    for key, value in table.items():
        if key not in allowed:
            raise error(where, f"{prefix}{key}", value, "unknown key")


def checked(
    value: Any,
    field: str,
    where: str,
    error: type[RecordError],
    *,
    unit: str,
    refusal: Callable[[float], str | None] | None = None,
) -> float:
    """``value`` as a float: a finite real number (not a bool) for which ``refusal`` gives no
    reason, or ``error`` naming ``field``, the value and the reason (the unit in the text)."""
    if isinstance(value, bool) or not isinstance(value, int | float) or not math.isfinite(value):
        raise error(where, field, value, f"must be a finite number ({unit})")
    if refusal is not None and (reason := refusal(float(value))) is not None:
        raise error(where, field, value, reason)
    return float(value)


def number(
    value: Any, field: str, where: str, error: type[RecordError], *, unit: str, positive: bool = False
) -> float:
    """``value`` as a finite float (> 0 with ``positive``, else >= 0), or ``error``."""
    found = checked(value, field, where, error, unit=unit)
    if positive and found <= 0.0:
        raise error(where, field, value, f"must be > 0 ({unit})")
    if found < 0.0:
        raise error(where, field, value, f"must be >= 0 ({unit})")
    return found


def efficiency_refusal(value: float) -> str | None:
    """Why ``value`` is no efficiency eta in (0, 1] (1), or None where it is one."""
    return None if 0.0 < value <= 1.0 else "must be in (0, 1] (1)"


def named_record(
    path: str | Path, allowed: set[str], error: type[RecordError]
) -> tuple[str, dict[str, Any], str]:
    """``(where, data, name)`` of a record whose top-level keys are ``allowed`` and whose ``name``
    is a non-empty string, or ``error``."""
    where = str(path)
    data = read_toml(path, error)
    refuse_unknown(data, allowed, where, "", error)
    name = data.get("name")
    if not isinstance(name, str) or not name.strip():
        raise error(where, "name", name, "required, a non-empty string")
    return where, data, name
