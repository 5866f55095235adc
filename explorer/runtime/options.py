"""Options of a plug-in as a frozen dataclass that checks itself (the base of every strategy's).

A subclass declares its fields with defaults and units in the field docs, and
:meth:`Options.validate` raises :class:`~explorer.exceptions.InvalidInputError`
for a value out of its domain. Values arriving from JSON or the command line
(lists for tuples, ints for floats) are coerced to the declared types first, so
``Options(**json.loads(...))`` and ``asdict(options)`` round-trip.
"""

from __future__ import annotations

import difflib
import math
from collections.abc import Mapping
from dataclasses import asdict, dataclass, fields, replace
from typing import Any, Self

from explorer.exceptions import InvalidInputError


def _coerce(owner: str, name: str, kind: str, value: Any) -> Any:
    """``value`` as the annotated type ``kind`` (a string, postponed annotations)."""
    kind = kind.replace(" ", "")
    try:
        if kind.endswith("|None"):
            return None if value is None else _coerce(owner, name, kind[:-5], value)
        if kind == "float":
            if isinstance(value, bool):
                raise TypeError("a boolean is not a number")
            return float(value)
        if kind == "int":
            if isinstance(value, bool) or float(value) != int(value):
                raise TypeError("not a whole number")
            return int(value)
        if kind == "bool":
            if not isinstance(value, bool):
                raise TypeError("not true or false")
            return value
        if kind == "str":
            if not isinstance(value, str):
                raise TypeError("not a string")
            return value
        if kind.startswith("tuple[") and kind.endswith("]"):
            if isinstance(value, str | bytes | Mapping):
                raise TypeError("not a sequence")
            items = kind[6:-1].split(",")
            values = tuple(value)
            if len(items) == 2 and items[1] == "...":
                return tuple(_coerce(owner, name, items[0], v) for v in values)
            if len(values) != len(items):
                raise TypeError(f"needs {len(items)} values")
            return tuple(_coerce(owner, name, k, v) for k, v in zip(items, values, strict=True))
    except (TypeError, ValueError, OverflowError) as exc:
        raise InvalidInputError(f"{owner}.{name} must be {kind}, got {value!r} ({exc})") from exc
    return value


@dataclass(frozen=True)
class Options:
    """Base of options dataclasses: coerced, validated, JSON-ready."""

    def __post_init__(self) -> None:
        owner = type(self).__name__
        for f in fields(self):
            value = _coerce(owner, f.name, str(f.type), getattr(self, f.name))
            object.__setattr__(self, f.name, value)
        self.validate()

    def validate(self) -> None:
        """Raise :class:`InvalidInputError` for a value out of its domain (subclasses extend)."""

    @classmethod
    def of(cls, options: Options | None = None, /, **values: Any) -> Self:
        """``options`` (or the defaults) with ``values`` replaced.

        Raises:
            InvalidInputError: an option this class does not have (the message lists
                them, with the closest), options of another class, or a bad value.
        """
        known = [f.name for f in fields(cls)]
        for name in values:
            if name not in known:
                close = difflib.get_close_matches(name, known, n=1)
                guess = f"; did you mean {close[0]!r}?" if close else ""
                raise InvalidInputError(
                    f"{cls.__name__} has no option {name!r}{guess}; options: "
                    f"{', '.join(sorted(known)) or '(none)'}"
                )
        if options is None:
            return cls(**values)
        if not isinstance(options, cls):
            raise InvalidInputError(f"expected {cls.__name__}, got {type(options).__name__}")
        return replace(options, **values) if values else options

    def to_json(self) -> dict[str, Any]:
        """The options as JSON-ready values (tuples as lists)."""

        def plain(v: Any) -> Any:
            return [plain(x) for x in v] if isinstance(v, tuple | list) else v

        return {k: plain(v) for k, v in asdict(self).items()}

    # -- checks for validate() ----------------------------------------------------------
    def _fail(self, name: str, expected: str) -> InvalidInputError:
        return InvalidInputError(
            f"{type(self).__name__}.{name} must be {expected}, got {getattr(self, name)!r}"
        )

    def require_finite(self, *names: str) -> None:
        """Each named option is a finite number (or a tuple of them)."""
        for n in names:
            v = getattr(self, n)
            if not all(math.isfinite(x) for x in (v if isinstance(v, tuple) else (v,))):
                raise self._fail(n, "finite")

    def require_at_least(self, low: float, *names: str) -> None:
        """Each named option (or each value of a tuple) is finite and ``>= low``."""
        self.require_finite(*names)
        for n in names:
            v = getattr(self, n)
            if not all(x >= low for x in (v if isinstance(v, tuple) else (v,))):
                raise self._fail(n, f">= {low}")

    def require_positive(self, *names: str, optional: bool = False) -> None:
        """Each named option is finite and ``> 0`` (``optional``: or None)."""
        for n in names:
            v = getattr(self, n)
            if v is None and optional:
                continue
            if not all(math.isfinite(x) and x > 0 for x in (v if isinstance(v, tuple) else (v,))):
                raise self._fail(n, "> 0" + (" or None" if optional else ""))
