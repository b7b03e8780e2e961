"""One schema helper for every CORHDA configuration file (robot descriptions and their overlays,
plant profiles, controller configurations, force pairs, the launcher's scenarios and params files,
axis mappings, pick-pose files): keys, types, shapes, ranges, required and optional fields, stated
once per file as a tree of specs.

A spec checks a parsed YAML value and returns it converted (floats, read-only numpy arrays,
dicts with the defaults of absent optional keys filled in). A bad value raises the caller's error
type with ONE line naming the file, the key path and what was expected::

    corhda.yaml: winch.drum_radius_m: expected a number in (0, 1], got 'twenty'

The input is never modified, so a refused file changes nothing. Plain Python and numpy (no rclpy).

Rules every spec follows:

* a key outside a :class:`Map`'s fields is refused (``unknown key; allowed here: ...``) unless the
  map has an ``other`` spec for free names (end-effectors, gain sets);
* a field without a default is required (``missing; expected ...``); an absent optional field
  takes its default, checked like a given value (a default of ``None`` is left to the caller);
* an optional :class:`Map` (one with a default) given as null (``friction:`` with nothing after it)
  is empty, and so is a :class:`ListOf` given as null (unless it must be non-empty);
* numbers are finite; a bool is never a number (nor one of a :class:`Choice` of numbers); shapes
  may name a dimension (``("m", 3)``) set by an earlier sibling field (``Int(..., dim="m")``) or
  by :meth:`Where.with_dims`;
* a value of two forms (a string or a list of strings) is an :class:`AnyOf` of both.
"""

from __future__ import annotations

import copy
import dataclasses
import math
import re
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, NoReturn

import numpy as np
import yaml

#: no default: the field is required
REQUIRED: Any = type("Required", (), {"__repr__": lambda self: "REQUIRED"})()
#: longest rendering of an offending value in a message
MAX_SHOWN = 80


class SchemaError(ValueError):
    """A configuration value is malformed (the default error type; each file passes its own)."""


def show(value: Any) -> str:
    """A value as a message shows it: its repr on one line, cut to MAX_SHOWN characters."""
    text = " ".join(repr(value).split())
    return text if len(text) <= MAX_SHOWN else text[:MAX_SHOWN - 3] + "..."


def one_line(text: str) -> str:
    """``text`` with its line breaks (and the blanks around them) replaced by one space."""
    return re.sub(r"\s*\n\s*", " ", text).strip()


def _g(x: float) -> str:
    return f"{x:g}"


@dataclass(frozen=True)
class Where:
    """Where a value sits: the file (``source``), the key path and the dimensions named so far;
    :meth:`fail` raises ``error`` with one line naming both."""

    error: type[ValueError] = SchemaError
    source: str = ""
    path: str = ""
    dims: Mapping[str, int] = field(default_factory=dict)

    def key(self, key: Any) -> Where:
        return dataclasses.replace(self, path=f"{self.path}.{key}" if self.path else str(key))

    def index(self, i: int) -> Where:
        return dataclasses.replace(self, path=f"{self.path}[{i}]")

    def with_dims(self, **dims: int) -> Where:
        return dataclasses.replace(self, dims={**self.dims, **dims})

    def message(self, what: str) -> str:
        """``<source>: <key path>: <what>`` on one line (the root's path reads ``top level``)."""
        where = ": ".join(p for p in (self.source, self.path or "top level") if p)
        return one_line(f"{where}: {what}")

    def fail(self, what: str) -> NoReturn:
        raise self.error(self.message(what))


class Spec:
    """What one value must be; :meth:`check` returns it converted or raises via ``at.fail``."""

    def __init__(self, *, default: Any = REQUIRED, expected: str | None = None, dim: str | None = None):
        self.default = default
        self.expected = expected          # the wording of "what was expected" (else describe())
        self.dim = dim                    # names a dimension for the sibling fields after it

    @property
    def required(self) -> bool:
        return self.default is REQUIRED

    def describe(self, at: Where) -> str:
        return self.expected or self._describe(at)

    def _describe(self, at: Where) -> str:
        return "a value"

    def absent(self, at: Where) -> Any:
        """The value of an absent key: the default (checked), else a 'missing' error."""
        if self.required:
            at.fail(f"missing; expected {self.describe(at)}")
        return None if self.default is None else self.check(copy.deepcopy(self.default), at)

    def check(self, value: Any, at: Where) -> Any:
        return value

    def wrong(self, value: Any, at: Where) -> NoReturn:
        at.fail(f"expected {self.describe(at)}, got {show(value)}")


class Value(Spec):
    """Anything (a name, a free-text description, a documentation section)."""


class Str(Spec):
    def __init__(self, *, nonempty: bool = False, **kw: Any):
        super().__init__(**kw)
        self.nonempty = nonempty

    def _describe(self, at: Where) -> str:
        return "a non-empty string" if self.nonempty else "a string"

    def check(self, value: Any, at: Where) -> str:
        if not isinstance(value, str) or (self.nonempty and not value):
            self.wrong(value, at)
        return value


class Bool(Spec):
    def _describe(self, at: Where) -> str:
        return "true or false"

    def check(self, value: Any, at: Where) -> bool:
        if not isinstance(value, bool):
            self.wrong(value, at)
        return value


class Choice(Spec):
    """One of a few values (compared with ``==``)."""

    def __init__(self, values: Sequence[Any], **kw: Any):
        super().__init__(**kw)
        self.values = tuple(values)

    def _describe(self, at: Where) -> str:
        names = [repr(v) for v in self.values]
        return names[0] if len(names) == 1 else " or ".join(names) if len(names) == 2 else f"one of {', '.join(names)}"

    def check(self, value: Any, at: Where) -> Any:
        if not any(value == v and isinstance(value, bool) == isinstance(v, bool) for v in self.values):
            self.wrong(value, at)
        return value


class Instance(Spec):
    """A value of one of a few Python types, returned as it is (no conversion, no range): a ROS
    parameter's scalar, an environment variable's value. ``expected`` words the message."""

    def __init__(self, *types: type, **kw: Any):
        super().__init__(**kw)
        self.types = types

    def _describe(self, at: Where) -> str:
        return " or ".join(f"{'an' if t.__name__[0] in 'aeiou' else 'a'} {t.__name__}" for t in self.types)

    def check(self, value: Any, at: Where) -> Any:
        if not isinstance(value, self.types):
            self.wrong(value, at)
        return value


def _range_text(lo: float | None, hi: float | None, lo_open: bool, hi_open: bool) -> str:
    if lo is not None and hi is not None:
        return f" in {'(' if lo_open else '['}{_g(lo)}, {_g(hi)}{')' if hi_open else ']'}"
    if lo is not None:
        return f" {'>' if lo_open else '>='} {_g(lo)}"
    if hi is not None:
        return f" {'<' if hi_open else '<='} {_g(hi)}"
    return ""


class _Ranged(Spec):
    def __init__(self, lo: float | None = None, hi: float | None = None, *, lo_open: bool = False,
                 hi_open: bool = False, **kw: Any):
        super().__init__(**kw)
        self.lo, self.hi, self.lo_open, self.hi_open = lo, hi, lo_open, hi_open

    def in_range(self, shown: Any, v: float, at: Where) -> None:
        lo, hi = self.lo, self.hi
        if lo is not None and (v < lo or (self.lo_open and v == lo)):
            at.fail(f"{shown} below the allowed range ({'>' if self.lo_open else '>='} {_g(lo)})")
        if hi is not None and (v > hi or (self.hi_open and v == hi)):
            at.fail(f"{shown} above the allowed range ({'<' if self.hi_open else '<='} {_g(hi)})")


class Num(_Ranged):
    """A finite number, as a float, in an optional range. ``strings``: also a numeric string (PyYAML
    reads ``1.0e5``, without the exponent's sign, as one); ``words``: strings passed through
    (``derived``); ``noun``: how the message names a number."""

    def __init__(self, lo: float | None = None, hi: float | None = None, *, strings: bool = True,
                 words: Sequence[str] = (), noun: str = "a number", **kw: Any):
        super().__init__(lo, hi, **kw)
        self.strings, self.words, self.noun = strings, tuple(words), noun

    def _describe(self, at: Where) -> str:
        text = self.noun + _range_text(self.lo, self.hi, self.lo_open, self.hi_open)
        return " or ".join([text, *(repr(w) for w in self.words)])

    def check(self, value: Any, at: Where) -> Any:
        v = value
        if isinstance(v, str) and v in self.words:
            return v
        if isinstance(v, str) and self.strings:
            try:
                v = float(v)
            except ValueError:
                self.wrong(value, at)
        if isinstance(v, bool) or not isinstance(v, (int, float)) or not math.isfinite(v):
            self.wrong(value, at)
        self.in_range(v, v, at)
        return float(v)


class Int(_Ranged):
    """An integer in an optional range (never a bool). ``integral``: a float with an integral value
    (``25.0``) is accepted too, as an int."""

    def __init__(self, lo: int | None = None, hi: int | None = None, *, integral: bool = False, **kw: Any):
        super().__init__(lo, hi, **kw)
        self.integral = integral

    def _describe(self, at: Where) -> str:
        return "an integer" + _range_text(self.lo, self.hi, self.lo_open, self.hi_open)

    def check(self, value: Any, at: Where) -> int:
        ok = (int, float) if self.integral else int
        if isinstance(value, bool) or not isinstance(value, ok):
            self.wrong(value, at)
        if isinstance(value, float) and not (math.isfinite(value) and value.is_integer()):
            self.wrong(value, at)
        v = int(value)
        self.in_range(value, v, at)
        return v


class Array(Spec):
    """A finite float array of a fixed shape (an entry may name a dimension, e.g. ``("m", 3)``),
    optionally with every element in [lo, hi]; returned read-only (a copy: the input is untouched).
    ``zeros``: the word ``zeros`` stands for an all-zero array."""

    def __init__(self, shape: Sequence[int | str], *, lo: float | None = None, hi: float | None = None,
                 zeros: bool = False, **kw: Any):
        super().__init__(**kw)
        self.shape, self.lo, self.hi, self.zeros = tuple(shape), lo, hi, zeros

    def resolve(self, at: Where) -> tuple[int, ...]:
        return tuple(at.dims[d] if isinstance(d, str) else d for d in self.shape)

    def _describe(self, at: Where) -> str:
        shape = self.resolve(at) if all(not isinstance(d, str) or d in at.dims for d in self.shape) else self.shape
        return f"an array of shape {shape}"

    def check(self, value: Any, at: Where) -> np.ndarray:
        shape = self.resolve(at)
        if self.zeros and isinstance(value, str) and value == "zeros":
            value = np.zeros(shape)
        if isinstance(value, (str, bool)):
            self.wrong(value, at)
        try:
            a = np.array(value, dtype=float)
        except (TypeError, ValueError) as exc:
            at.fail(f"expected {self.describe(at)}, not a numeric array ({exc})")
        if a.shape != shape:
            at.fail(f"shape {a.shape}, expected {shape}")
        if not np.all(np.isfinite(a)):
            at.fail("contains non-finite values")
        if (self.lo is not None and np.any(a < self.lo)) or (self.hi is not None and np.any(a > self.hi)):
            at.fail(f"values must lie in [{_g(self.lo if self.lo is not None else -math.inf)}, "
                    f"{_g(self.hi if self.hi is not None else math.inf)}]")
        a.setflags(write=False)
        return a


class ListOf(Spec):
    """A list (null: empty) whose items each match ``item``; the message names ``path[i]``.
    ``nonempty``: at least one item (null then is refused too)."""

    def __init__(self, item: Spec, *, nonempty: bool = False, **kw: Any):
        super().__init__(**kw)
        self.item, self.nonempty = item, nonempty

    def _describe(self, at: Where) -> str:
        return "a non-empty list" if self.nonempty else "a list"

    def check(self, value: Any, at: Where) -> list[Any]:
        if value is None and not self.nonempty:
            return []
        if not isinstance(value, (list, tuple)) or (self.nonempty and not value):
            self.wrong(value, at)
        return [self.item.check(v, at.index(i)) for i, v in enumerate(value)]


class _Miss(ValueError):
    """An alternative of :class:`AnyOf` that does not match (``path``: where it failed)."""

    def __init__(self, message: str, path: str):
        super().__init__(message)
        self.path = path


@dataclass(frozen=True)
class _Probe(Where):
    """A :class:`Where` whose failures are :class:`_Miss` (trying an alternative)."""

    def fail(self, what: str) -> NoReturn:
        raise _Miss(self.message(what), self.path)


class AnyOf(Spec):
    """The first of ``specs`` the value matches (its conversion). When none does, an alternative
    that failed inside the value (a list item, a mapping's key: its container matched) is the
    message; else ``expected <each alternative> or ..., got <value>``."""

    def __init__(self, *specs: Spec, **kw: Any):
        super().__init__(**kw)
        self.specs = specs

    def _describe(self, at: Where) -> str:
        return " or ".join(s.describe(at) for s in self.specs)

    def check(self, value: Any, at: Where) -> Any:
        probe = _Probe(at.error, at.source, at.path, at.dims)
        inner: list[_Miss] = []
        for spec in self.specs:
            try:
                return spec.check(value, probe)
            except _Miss as miss:
                if len(miss.path) > len(at.path):
                    inner.append(miss)
        if inner:
            if isinstance(at, _Probe):
                raise inner[0]
            raise at.error(str(inner[0]))
        self.wrong(value, at)


class Map(Spec):
    """A mapping (null, when optional: empty) with the named ``fields``; other keys are refused, or checked by
    ``other`` when given (free names). ``exact``: every field and no other, in one message;
    ``nonempty``: at least one key; ``unknown``: how a refused key is called."""

    def __init__(self, fields: Mapping[str, Spec] | None = None, *, other: Spec | None = None, exact: bool = False,
                 nonempty: bool = False, unknown: str = "unknown key", **kw: Any):
        super().__init__(**kw)
        self.fields: dict[str, Spec] = dict(fields or {})
        self.other, self.exact, self.nonempty, self.unknown = other, exact, nonempty, unknown

    def _describe(self, at: Where) -> str:
        if self.exact:
            return f"a mapping of exactly {list(self.fields)}"
        return "a non-empty mapping" if self.nonempty else "a mapping"

    def check(self, value: Any, at: Where) -> dict[Any, Any]:
        if value is None and not self.required:
            value = {}
        if not isinstance(value, Mapping):
            self.wrong(value, at)
        if self.exact and set(value) != set(self.fields):
            missing = [k for k in self.fields if k not in value]
            extra = [str(k) for k in value if k not in self.fields]
            detail = "; ".join(s for s in (f"missing {', '.join(missing)}" if missing else "",
                                           f"unknown {', '.join(extra)}" if extra else "") if s)
            at.fail(f"expected exactly {list(self.fields)} ({detail})")
        if self.nonempty and not value:
            self.wrong(value, at)
        if self.other is None:
            for key in value:
                if key not in self.fields:
                    at.key(key).fail(f"{self.unknown}; allowed here: {', '.join(self.fields) or 'none'}")
        out: dict[Any, Any] = {}
        here = at
        for key, spec in self.fields.items():
            where = here.key(key)
            out[key] = spec.check(value[key], where) if key in value else spec.absent(where)
            if spec.dim is not None:
                here = here.with_dims(**{spec.dim: out[key]})
        if self.other is not None:
            for key, v in value.items():
                if key not in self.fields:
                    out[key] = self.other.check(v, here.key(key))
        return out


def check(spec: Spec, value: Any, error: type[ValueError] = SchemaError, source: str = "", **dims: int) -> Any:
    """``spec.check`` of a whole file's content: errors are ``error``s prefixed with ``source``."""
    return spec.check(value, Where(error, source, "", dims))


# ----------------------------------------------------------------------------------------
# shared pieces of the files' formats


def has_key_path(raw: Any, dotted: str) -> bool:
    """Whether the dotted key path (``geometry.pulley_radius_m``) exists in ``raw``."""
    node: Any = raw
    for part in dotted.split("."):
        if not isinstance(node, Mapping) or part not in node:
            return False
        node = node[part]
    return True


def check_assumptions(raw: Mapping[str, Any], at: Where) -> dict[str, str]:
    """The ``assumptions`` section of a file: each key names an existing dotted key path of the
    file and gives a non-empty reason."""
    section = raw.get("assumptions")
    if section is None:
        return {}
    here = at.key("assumptions")
    if not isinstance(section, Mapping):
        here.fail(f"expected a mapping key path -> reason, got {show(section)}")
    for key, reason in section.items():
        if not has_key_path(raw, str(key)):
            here.key(key).fail("names a key that does not exist")
        if not isinstance(reason, str) or not reason.strip():
            here.key(key).fail("needs a reason")
    return dict(section)


def merge_overrides(base: Any, over: Any, at: Where, what: str = "the base") -> dict[str, Any]:
    """A deep copy of the mapping ``base`` with the mapping ``over`` deep-merged into it; every key
    of ``over`` must exist in ``base`` (same keys, same units). Neither input is modified."""
    if not isinstance(base, Mapping):
        at.fail(f"{what} is not a mapping")
    merged = copy.deepcopy(dict(base))

    def merge(into: dict[str, Any], over: Any, here: Where) -> None:
        if not isinstance(over, Mapping):
            here.fail(f"expected a mapping, got {show(over)}")
        for key, value in over.items():
            where = here.key(key)
            if key not in into:
                where.fail(f"not a key of {what}")
            if isinstance(value, Mapping):
                if not isinstance(into[key], dict):
                    where.fail(f"{what} has a value here, not a mapping")
                merge(into[key], value, where)
            else:
                into[key] = copy.deepcopy(value)

    merge(merged, {} if over is None else over, at)
    return merged


def read_yaml(path: Path, what: str, error: type[ValueError] = SchemaError, hint: str = "") -> Any:
    """A YAML file's content; a file that cannot be read, is not text or is not YAML raises
    ``error`` with one line naming it (``hint`` follows a file that cannot be read)."""
    try:
        text = Path(path).read_text()
    except OSError as exc:
        raise error(one_line(f"cannot read {what} {path}: {exc}{hint}")) from exc
    except UnicodeDecodeError as exc:
        raise error(one_line(f"{path}: not a text (YAML) file: {exc}")) from exc
    try:
        return yaml.safe_load(text)
    except yaml.YAMLError as exc:
        raise error(one_line(f"{path}: invalid YAML: {exc}")) from exc
