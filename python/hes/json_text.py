"""JSON text from users, read strictly: a key that appears twice in one object is refused, where
Python's reader would silently keep the last value (docs/robustness.md, rule 6). The core's own
JSON reader (vehicle files) refuses it the same way. And for JSON written: number_or_null."""
from __future__ import annotations

import json
import math
from typing import Any


class DuplicateKey(Exception):
    """Not a ValueError on purpose: callers catch ValueError as "not valid JSON"."""

    def __init__(self, key: str):
        super().__init__(key)
        self.key = key


def _unique_keys(pairs: list[tuple[str, Any]]) -> dict:
    document = dict(pairs)
    if len(document) != len(pairs):
        seen: set[str] = set()
        for key, _ in pairs:
            if key in seen:
                raise DuplicateKey(key)
            seen.add(key)
    return document


def loads(text: str | bytes, **kwargs) -> Any:
    """json.loads, refusing a key twice in one object (raises DuplicateKey naming it)."""
    return json.loads(text, object_pairs_hook=_unique_keys, **kwargs)


def number_or_null(value: float) -> float | None:
    """value for a JSON document: None (null) where it is NaN or infinite, which JSON has no number for."""
    return value if math.isfinite(value) else None
