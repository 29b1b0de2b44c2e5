"""Slow outside references kept in pytest's cache."""

import hashlib
from typing import Any, Callable


def kept(cache, key: str, inputs: bytes, compute: Callable[[], Any]) -> Any:
    """compute(), kept in pytest's cache under key and a digest of inputs (cache None:
    computed each time). For a slow outside reference (rosidl's parser, scipy.signal)
    whose JSON result is a function of inputs alone: a fresh clone, as in CI, or any
    changed input computes it again."""
    digest = hashlib.sha256(inputs).hexdigest()
    entry = cache.get(key, None) if cache is not None else None
    if entry and entry.get("inputs") == digest:
        return entry["value"]
    value = compute()
    if cache is not None:
        cache.set(key, {"inputs": digest, "value": value})
    return value
