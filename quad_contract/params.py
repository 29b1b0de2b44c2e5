"""Declarative parameter specs (pure, no rclpy).

Each node's settings are listed once, as ``Param`` entries next to the core that uses
them. The node declares them as ROS parameters; the orchestrator checks scenario files
against the same entries before any process starts, so a bad value is reported with
its file, key and expected type or range instead of surfacing as a crash mid-run.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any, Iterable, Sequence

import numpy as np

Value = bool | int | float | str | list
INT64_MIN, INT64_MAX = -(2 ** 63), 2 ** 63 - 1  # a ROS integer parameter


class ParamError(ValueError):
    """A parameter value that does not fit its spec; the message is one line."""


YAML_BOOLS = ("on", "off", "yes", "no", "true", "false")  # read as booleans, unquoted


@dataclass(frozen=True)
class Param:
    """One ROS parameter: its default fixes its type (bool, int, float, str, list of float,
    or list of str when choices are given)."""

    name: str
    default: Value
    description: str
    unit: str = ""
    low: float | None = None
    high: float | None = None
    strictly_positive: bool = False
    choices: tuple[str, ...] | None = None
    length: int | None = None

    @property
    def is_text_list(self) -> bool:
        """A list of free strings: its default is a non-empty list of str."""
        return isinstance(self.default, list) and bool(self.default) and isinstance(
            self.default[0], str)

    @property
    def kind(self) -> str:
        return type(self.default).__name__

    def expected(self) -> str:
        """Human-readable type and range, for error messages and docs."""
        if self.choices and not isinstance(self.default, list):
            return "one of " + ", ".join(self.choices)
        if isinstance(self.default, list) and self.choices:
            return "a list of " + ", ".join(self.choices)
        if self.is_text_list:
            return "a list of strings"
        if isinstance(self.default, list):
            text = f"a list of {self.length} numbers" if self.length else "a list of numbers"
        else:
            text = {"bool": "true or false", "int": "an integer", "float": "a number",
                    "str": "a string"}[self.kind]
        bounds = []
        if self.strictly_positive:
            bounds.append("> 0")
        if self.low is not None:
            bounds.append(f">= {self.low:g}")
        if self.high is not None:
            bounds.append(f"<= {self.high:g}")
        return text + (" " + " and ".join(bounds) if bounds else "")

    def check(self, value: Any) -> Value:
        """Return value in the spec's type (ints accepted for floats) or raise ParamError."""
        if isinstance(self.default, list):
            if not isinstance(value, list) or (self.length and len(value) != self.length):
                raise ParamError(f"expected {self.expected()}, got {value!r}")
            if self.choices or self.is_text_list:
                if not all(isinstance(v, str) and (not self.choices or v in self.choices)
                           for v in value):
                    raise ParamError(f"expected {self.expected()}, got {value!r}")
                return list(value)
            return [self._number(v) for v in value]
        if isinstance(self.default, bool):
            if not isinstance(value, bool):
                raise ParamError(f"expected {self.expected()}, got {value!r}")
            return value
        if isinstance(self.default, str):
            if isinstance(value, bool):   # `off` typed for a text: YAML made it False
                example = next((c for c in self.choices or () if c in YAML_BOOLS), "off")
                raise ParamError(f"expected {self.expected()}, got {value!r}: YAML, as ROS "
                                 f"reads it, takes on, off, yes, no, true and false for "
                                 f"booleans; quote the text, e.g. '{example}'")
            if not isinstance(value, str) or (self.choices and value not in self.choices):
                raise ParamError(f"expected {self.expected()}, got {value!r}")
            return value
        if isinstance(self.default, int):
            if isinstance(value, bool) or not isinstance(value, int):
                raise ParamError(f"expected {self.expected()}, got {value!r}")
            if not INT64_MIN <= value <= INT64_MAX:
                raise ParamError(f"expected {self.expected()}, got {value!r} (ROS integer "
                                 f"parameters are 64-bit: {INT64_MIN} to {INT64_MAX})")
            self._range(value)
            return value
        return self._number(value)

    def _number(self, value: Any) -> float:
        if isinstance(value, bool) or not isinstance(value, (int, float)):
            raise ParamError(f"expected {self.expected()}, got {value!r}")
        value = float(value)
        if not math.isfinite(value):
            raise ParamError(f"expected {self.expected()}, got {value!r} (not finite)")
        self._range(value)
        return value

    def _range(self, value: float) -> None:
        if ((self.strictly_positive and value <= 0)
                or (self.low is not None and value < self.low)
                or (self.high is not None and value > self.high)):
            raise ParamError(f"expected {self.expected()}, got {value!r}")


def by_name(specs: Iterable[Param]) -> dict[str, Param]:
    return {p.name: p for p in specs}


def resolve(specs: Sequence[Param], given: dict[str, Any]) -> dict[str, Value]:
    """Defaults overlaid with given values, each checked; unknown names are refused."""
    table = by_name(specs)
    unknown = sorted(set(given) - set(table))
    if unknown:
        raise ParamError(f"unknown parameter {unknown[0]!r}; known: {', '.join(sorted(table))}")
    out: dict[str, Value] = {p.name: p.default for p in specs}
    for name, value in given.items():
        try:
            out[name] = table[name].check(value)
        except ParamError as err:
            raise ParamError(f"{name}: {err}") from None
    return out


def texts_of(values: dict[str, Value]) -> tuple[tuple[str, Any], ...]:
    """The values that are not numbers (texts, bools, lists of texts), sorted: what the
    runs of one batch must share (``stack_values``)."""
    return tuple(sorted((name, tuple(v) if isinstance(v, list) else v)
                        for name, v in values.items() if not _numeric(v)))


def stack_values(runs: Sequence[dict[str, Value]]) -> dict[str, Any]:
    """Resolved values of N runs as one batch takes them: a number becomes the (N,)
    array of the runs' values, a list of k numbers a (k, N) array; a text stays one text.

    ValueError when the runs' texts differ (a batch shares them)."""
    texts = {texts_of(values) for values in runs}
    if len(texts) != 1:
        raise ValueError(f"the runs of a batch share their text values; got {sorted(texts)}")
    out: dict[str, Any] = {name: list(v) if isinstance(v, tuple) else v
                           for name, v in texts.pop()}
    for name, value in runs[0].items():
        if _numeric(value):
            out[name] = np.array([values[name] for values in runs], dtype=float).T
    return out


def _numeric(value: Any) -> bool:
    items = value if isinstance(value, list) else [value]
    return all(isinstance(v, (int, float)) and not isinstance(v, bool) for v in items)


EXECUTOR_PARAM = Param("executor", "events", "rclpy executor spinning the node: events "
                       "(rclpy.experimental.EventsExecutor) or single (SingleThreadedExecutor)",
                       choices=("single", "events"))
