"""The typed reading of one TOML table of a robot spec file: every error names the table,
the field and its valid range or values (`robots.spec_file` reads the whole file with it)."""

from __future__ import annotations

import math


class SpecError(ValueError):
    """A spec file that cannot be used; the message names the file and the field."""


class SpecWarning(UserWarning):
    """A spec or model that loads, but not as written (the message names the field and a fix)."""


# fields renamed since the format was published: old name -> new name (an error names the new)
RENAMED_FIELDS: dict[str, str] = {"tau": "step_time"}  # [step_timing]


class SpecTable:
    """One TOML table; reads typed fields and refuses unknown ones."""

    def __init__(self, where: str, data: dict, allowed: tuple[str, ...]) -> None:
        self.where = where
        if not isinstance(data, dict):
            raise SpecError(f"{where} must be a table")
        unknown = sorted(set(data) - set(allowed))
        renamed = [f"{k!r} is now {RENAMED_FIELDS[k]!r}" for k in unknown if k in RENAMED_FIELDS]
        if renamed:
            raise SpecError(f"{where}: renamed field(s): {'; '.join(renamed)}")
        if unknown:
            raise SpecError(f"{where}: unknown field(s) {unknown}; valid: {', '.join(allowed)}")
        self.data = data

    def _missing(self, key: str):
        raise SpecError(f"{self.where}: field {key!r} is required")

    def text(self, key: str, default=..., choices: tuple[str, ...] | None = None):
        value = self.data.get(key, default)
        if value is ...:
            self._missing(key)
        if value is not None and not isinstance(value, str):
            raise SpecError(f"{self.where}: {key} must be a string, got {value!r}")
        if choices is not None and value not in choices:
            raise SpecError(
                f"{self.where}: {key} must be one of {', '.join(choices)}; got {value!r}"
            )
        return value

    def flag(self, key: str, default: bool) -> bool:
        value = self.data.get(key, default)
        if not isinstance(value, bool):
            raise SpecError(f"{self.where}: {key} must be true or false, got {value!r}")
        return value

    def number(self, key: str, default=..., low=-math.inf, high=math.inf, unit: str = ""):
        value = self.data.get(key, default)
        if value is ...:
            self._missing(key)
        if value is None:
            return None
        if isinstance(value, bool) or not isinstance(value, (int, float)):
            raise SpecError(f"{self.where}: {key} must be a number in [{low}, {high}] {unit}")
        if not (math.isfinite(value) and low <= value <= high):
            raise SpecError(f"{self.where}: {key} must be in [{low}, {high}] {unit}, got {value}")
        return float(value)

    def pair(self, key: str, default, low: float, high: float, unit: str) -> tuple[float, float]:
        value = self.data.get(key, default)
        ok = isinstance(value, (list, tuple)) and len(value) == 2
        ok = ok and all(isinstance(v, (int, float)) and not isinstance(v, bool) for v in value)
        if not ok or not (low <= value[0] < value[1] <= high):
            raise SpecError(
                f"{self.where}: {key} must be [min, max] with {low} <= min < max <= {high} "
                f"{unit}, got {value!r}"
            )
        return (float(value[0]), float(value[1]))

    def numbers_by_name(self, where: str, low: float, high: float, unit: str) -> dict:
        table = SpecTable(where, self.data, tuple(self.data))
        return {k: table.number(k, low=low, high=high, unit=unit) for k in self.data}

    def table(self, key: str, allowed: tuple[str, ...], required: bool = False) -> SpecTable:
        if key not in self.data and required:
            self._missing(key)
        return SpecTable(f"{self.where} [{key}]", self.data.get(key, {}), allowed)
