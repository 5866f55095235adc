"""Plug-in registries: one mechanism for planners, cost functions and strategies.

A :class:`Registry` maps names to entry points, as Gymnasium's ``envs/registration.py``
maps environment ids: a built-in is registered as a ``"module:attr"`` string (imported
on first use, so a registry costs nothing until it is asked) or as the object itself.
A name is looked up, in this order, as

1. a registered name (case, ``-`` for ``_`` and ``*`` for ``star`` are free, and
   aliases may be declared);
2. ``module:attr``, imported from ``sys.path`` with the current folder on it (a file
   of your own beside you works without installing anything);
3. an entry point of the registry's group, e.g. in an installed package's
   ``pyproject.toml``::

       [project.entry-points."space_sweeping.costs"]
       my_cost = "my_package.costs:MyCost"

An unknown name raises the registry's error, a subclass of :class:`UnknownPluginError`
whose message lists what is available and the closest name (``difflib``). The
mechanism lives in the lowest package that needs it (``planners`` registers planners
and costs; ``explorer`` registers strategies with the same class).
"""

from __future__ import annotations

import difflib
import importlib
import importlib.metadata
import sys
from collections.abc import Callable, Iterable, Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Generic, TypeVar

T = TypeVar("T")


class UnknownPluginError(LookupError):
    """No plug-in of a kind answers to a name (each package derives its own from this).

    Attributes:
        kind: what was looked up ("planner", "cost function", "strategy").
        name: the name asked for.
        available: the names that would have worked, sorted.
        suggestion: the closest available name, or None.
        hint: more advice (why a name is refused, how to add one).
    """

    def __init__(self, kind: str, name: str, available: Sequence[str], hint: str = "") -> None:
        self.kind = kind
        self.name = name
        self.available = tuple(sorted(available))
        close = difflib.get_close_matches(str(name).lower(), self.available, n=1, cutoff=0.6)
        self.suggestion = close[0] if close else None
        self.hint = hint
        msg = f"unknown {kind} {name!r}"
        if self.suggestion is not None:
            msg += f"; did you mean {self.suggestion!r}?"
        msg += f"; available: {', '.join(self.available)}"
        super().__init__(msg + (f" ({hint})" if hint else ""))

    def __str__(self) -> str:
        return str(self.args[0])


class PluginCheckError(AssertionError):
    """A plug-in failed its kind's checker (``check_cost``, ``check_strategy``).

    Attributes:
        plugin: what was checked (its name or class).
        problems: every check that failed, one line each.
    """

    def __init__(self, plugin: str, problems: Sequence[str]) -> None:
        self.plugin = plugin
        self.problems = tuple(problems)
        super().__init__(f"{plugin} fails its checks: " + "; ".join(self.problems))


def canonical_name(name: str) -> str:
    """The registry key of ``name``: lower case, ``_`` for ``-`` and spaces, ``star`` for ``*``."""
    return name.strip().lower().replace("*", "star").replace("-", "_").replace(" ", "_")


@dataclass(frozen=True)
class PluginSpec:
    """One registered plug-in.

    Attributes:
        name: its registry name.
        entry_point: ``"module:attr"`` (imported on :meth:`load`) or the object itself.
    """

    name: str
    entry_point: str | object

    def load(self) -> object:
        """The object the entry point names (imported now if it is a string).

        Raises:
            ImportError, AttributeError: it cannot be imported.
        """
        if not isinstance(self.entry_point, str):
            return self.entry_point
        return import_attr(self.entry_point)

    def to_json(self) -> dict[str, str]:
        """JSON-ready form: name and ``module:attr``."""
        ep = self.entry_point
        if not isinstance(ep, str):
            ep = f"{getattr(ep, '__module__', '?')}:{getattr(ep, '__qualname__', repr(ep))}"
        return {"name": self.name, "entry_point": ep}


def subclass_of(base: type) -> Callable[[str, object], Any]:
    """A registry's ``adapt`` for plug-ins that are subclasses of ``base`` (costs, strategies)."""

    def adapt(name: str, obj: object) -> type:
        if not (isinstance(obj, type) and issubclass(obj, base)):
            raise TypeError(f"{obj!r} is not a {base.__name__} subclass")
        return obj

    return adapt


def import_attr(ref: str) -> object:
    """Import ``module:attr`` (``attr`` may be dotted) with the current folder on ``sys.path``.

    Raises:
        ImportError, AttributeError: the module or the attribute is not there.
    """
    here = str(Path.cwd())
    if here not in sys.path:
        sys.path.append(here)
    return _import(ref)


def _import(ref: str) -> object:
    module, _, attr = ref.partition(":")
    if not module or not attr:
        raise ImportError(f"{ref!r} is not of the form module:attr")
    obj: object = importlib.import_module(module)
    for part in attr.split("."):
        obj = getattr(obj, part)
    return obj


def lazy_exports(package: str, exports: Mapping[str, str]
                 ) -> tuple[Callable[[str], object], Callable[[], list[str]]]:
    """A package's module ``__getattr__`` and ``__dir__`` that import each export on first use.

    ``exports`` maps a public name to ``"module:attr"``; the package stays light to
    import (nothing behind it is loaded until a name is asked for), as Gymnasium's
    ``wrappers/__init__.py`` does it. Use::

        __getattr__, __dir__ = lazy_exports(__name__, {"VoxelMap": "explorer.map:VoxelMap"})
    """

    def __getattr__(name: str) -> object:
        ref = exports.get(name)
        if ref is None:
            raise AttributeError(f"module {package!r} has no attribute {name!r}")
        value = _import(ref)
        setattr(sys.modules[package], name, value)  # later lookups are plain attributes
        return value

    def __dir__() -> list[str]:
        return sorted({*vars(sys.modules[package]), *exports})

    return __getattr__, __dir__


class Registry(Generic[T]):
    """Names -> plug-ins of one kind.

    Args:
        kind: what the plug-ins are, for messages ("cost function").
        group: the entry-point group installed packages register in.
        error: the error raised for an unknown name (a subclass of
            :class:`UnknownPluginError` that also derives the package's root error).
        adapt: turns a loaded object into a plug-in, raising ``TypeError`` (with
            the reason) for an object that is not one.
        builtins: ``name -> entry point`` registered at once.
        aliases: other spellings -> registered names.
        refused: names refused on purpose -> the reason (a hint in the error).
    """

    def __init__(
        self,
        kind: str,
        group: str,
        error: Callable[[str, Sequence[str], str], UnknownPluginError],
        adapt: Callable[[str, object], T],
        builtins: Mapping[str, str | object] | None = None,
        aliases: Mapping[str, str] | None = None,
        refused: Mapping[str, str] | None = None,
    ) -> None:
        self.kind = kind
        self.group = group
        self._error = error
        self._adapt = adapt
        self._specs: dict[str, PluginSpec] = {}
        self._aliases = {canonical_name(k): canonical_name(v) for k, v in (aliases or {}).items()}
        self._refused = {canonical_name(k): v for k, v in (refused or {}).items()}
        for name, ep in dict(builtins or {}).items():
            self.register(name, ep)

    def register(self, name: str, entry_point: str | object) -> None:
        """Register ``entry_point`` (``"module:attr"`` or the object) as ``name``."""
        key = canonical_name(name)
        self._specs[key] = PluginSpec(key, entry_point)

    def _entry_points(self) -> dict[str, importlib.metadata.EntryPoint]:
        return {ep.name: ep for ep in importlib.metadata.entry_points(group=self.group)}

    def names(self) -> list[str]:
        """Registered and installed names, sorted."""
        return sorted({*self._specs, *self._entry_points()})

    def registered(self) -> Iterable[PluginSpec]:
        """The registered specs (not the installed entry points), in registration order."""
        return tuple(self._specs.values())

    def _fail(self, name: str, hint: str) -> UnknownPluginError:
        return self._error(name, self.names(), hint)

    def load(self, name: str) -> T:
        """The plug-in named ``name`` (registered name, ``module:attr`` or entry point).

        Raises:
            UnknownPluginError: (the registry's subclass) nothing answers to ``name``,
                it cannot be imported, or it is not a plug-in of this kind.
        """
        if not isinstance(name, str) or not name.strip():
            raise self._fail(repr(name), f"a {self.kind} is named by a non-empty string")
        key = canonical_name(name)
        key = self._aliases.get(key, key)
        try:
            if key in self._specs:
                obj, label = self._specs[key].load(), key
            elif ":" in name:
                obj, label = import_attr(name.strip()), name.strip()
            elif name.strip() in (eps := self._entry_points()):
                obj, label = eps[name.strip()].load(), name.strip()
            elif key in self._refused:
                raise self._fail(name, self._refused[key])
            else:
                raise self._fail(name, f"or give module:Class, or install a package with a "
                                       f"{self.group!r} entry point")
        except (ImportError, AttributeError) as exc:
            raise self._fail(name, f"cannot import it: {exc}") from exc
        try:
            return self._adapt(label, obj)
        except TypeError as exc:
            raise self._fail(name, str(exc)) from exc

    def make(self, name: str, *args: Any, **kwargs: Any) -> Any:
        """``load(name)(*args, **kwargs)``: a new plug-in instance (classes) or result (factories).

        Raises:
            UnknownPluginError: as :meth:`load`.
        """
        obj: Any = self.load(name)
        return obj(*args, **kwargs)
