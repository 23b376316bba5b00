"""How a setting is declared and checked: field metadata, coercion, range and choice checks,
the error every check raises, and the close-match suggestions in its messages.

Nothing here knows which sections exist; :mod:`anticipate.config` declares them with
:func:`_setting` and passes its ``SECTIONS`` where a function needs the list of keys.
"""

from __future__ import annotations

import dataclasses
import functools
import math
import numbers
import typing
from collections.abc import Callable, Mapping, Sequence
from dataclasses import field
from typing import Any, ClassVar

from anticipate.console import did_you_mean

# TOML integers are 64-bit signed; keep every int inside that range so a config always
# round-trips through any TOML reader.
_INT_MIN, _INT_MAX = -(2**63), 2**63 - 1


class ConfigError(ValueError):
    """An invalid configuration: one line naming the key, the value and what is allowed.

    ``str(err)`` is ``problem [in source[, line N]][; hint]``, e.g.
    ``unknown key 'evolution.mutaton_rate' in run.toml; did you mean 'evolution.mutation_rate'?``.
    The parts are kept as attributes (``key``, ``source``, ``line``) for programs.
    """

    def __init__(
        self,
        problem: str,
        hint: str = "",
        *,
        key: str | None = None,
        source: str | None = None,
        line: int | None = None,
    ) -> None:
        self.problem = problem
        self.hint = hint
        self.key = key
        self.source = source
        self.line = line
        super().__init__(self._compose())

    def _compose(self) -> str:
        text = self.problem
        if self.source:
            text += f" in {self.source}"
            if self.line is not None:
                text += f", line {self.line}"
        if self.hint:
            text += f"; {self.hint}"
        return text

    def located(self, source: str | None, line: int | None = None) -> ConfigError:
        """The same error, attributed to ``source`` (kept if it already names one)."""
        if self.source or not source:
            return self
        return ConfigError(self.problem, self.hint, key=self.key, source=source, line=line)


# ---------------------------------------------------------------------------------------------
# field declarations

#: the allowed strings of a choice setting: fixed, or read from a registry at validation time
Choices = tuple[str, ...] | Callable[[], Sequence[str]]


def _setting(
    default: Any,
    doc: str,
    unit: str = "",
    *,
    ge: float | None = None,
    gt: float | None = None,
    le: float | None = None,
    lt: float | None = None,
    choices: Choices | None = None,
    since: str = "",
) -> Any:
    """A dataclass field with its documentation, unit and simple range/choice constraints.

    ``choices`` is a tuple of strings, or a function returning them: a registry's names
    (``controller.arch``), read each time a value is checked or documented, so that what is
    registered after import is accepted and listed.

    ``since`` marks a setting added after runs were already stored (the version that added
    it, e.g. ``"0.2"``).  While such a setting holds its default it is left out of the
    canonical TOML that :func:`anticipate.config.config_hash` hashes, so a run, champion or
    study stored before the setting existed keeps its identity (and resumes); the default
    must therefore be the behaviour the code had before.  The commented TOML of a run
    directory always writes it."""
    meta = {"doc": doc, "unit": unit, "ge": ge, "gt": gt, "le": le, "lt": lt, "choices": choices,
            "since": since}
    return field(default=default, metadata=meta)


def _choices(meta: Mapping[str, Any]) -> tuple[str, ...] | None:
    """The allowed strings of a field now (``None``: not a choice field)."""
    choices = meta.get("choices")
    if callable(choices):
        return tuple(choices())
    return choices


def _type_name(tp: Any) -> str:
    if tp is bool:
        return "a boolean (true/false)"
    if tp is int:
        return "an integer"
    if tp is float:
        return "a finite number"
    if tp is str:
        return "a string"
    return "an array of finite numbers"


def _allowed(tp: Any, meta: Mapping[str, Any]) -> str:
    """Human description of what a field accepts, e.g. ``a finite number in [0, 1]``."""
    choices = _choices(meta)
    if choices:
        return "one of " + ", ".join(repr(c) for c in choices)
    text = _type_name(tp)
    lo = ("[", meta["ge"]) if meta.get("ge") is not None else ("(", meta.get("gt"))
    hi = ("]", meta["le"]) if meta.get("le") is not None else (")", meta.get("lt"))

    def fmt(v: Any) -> str:
        return repr(v) if not isinstance(v, float) or not v.is_integer() else str(int(v))

    if lo[1] is not None and hi[1] is not None:
        text += f" in {lo[0]}{fmt(lo[1])}, {fmt(hi[1])}{hi[0]}"
    elif lo[1] is not None:
        text += f" {'>=' if lo[0] == '[' else '>'} {fmt(lo[1])}"
    elif hi[1] is not None:
        text += f" {'<=' if hi[0] == ']' else '<'} {fmt(hi[1])}"
    return text


# ---------------------------------------------------------------------------------------------
# checks


def _is_int(v: Any) -> bool:
    return isinstance(v, numbers.Integral) and not isinstance(v, bool)


def _is_real(v: Any) -> bool:
    return isinstance(v, numbers.Real) and not isinstance(v, bool) and not _is_bool_like(v)


def _is_bool_like(v: Any) -> bool:
    # numpy.bool_ is not a numbers.Real, but guard against any bool subclass-like scalar
    return type(v).__name__ in ("bool", "bool_")


def _coerce(key: str, tp: Any, meta: Mapping[str, Any], value: Any) -> Any:
    """Type-check ``value`` for a field of type ``tp``; return it in canonical Python form."""

    def bad_type() -> ConfigError:
        return ConfigError(
            f"invalid type for '{key}': {value!r} ({type(value).__name__})",
            f"allowed: {_allowed(tp, meta)}",
            key=key,
        )

    if tp is bool:
        if isinstance(value, bool):
            return value
        if _is_bool_like(value):
            return bool(value)
        raise bad_type()
    if tp is int:
        if not _is_int(value):
            raise bad_type()
        value = int(value)
        if not _INT_MIN <= value <= _INT_MAX:
            raise ConfigError(
                f"invalid value for '{key}': {value!r}", "allowed: a 64-bit integer", key=key
            )
        return value
    if tp is float:
        if not _is_real(value):
            raise bad_type()
        value = float(value)
        if not math.isfinite(value):
            raise ConfigError(
                f"invalid value for '{key}': {value!r}",
                f"allowed: {_allowed(tp, meta)}",
                key=key,
            )
        return value
    if tp is str:
        if not isinstance(value, str):
            raise bad_type()
        return value
    # tuple[float, ...]
    if isinstance(value, (str, bytes)) or not isinstance(value, Sequence):
        raise bad_type()
    items = []
    for v in value:
        if not _is_real(v) or not math.isfinite(float(v)):
            raise bad_type()
        items.append(float(v))
    return tuple(items)


def _check_range(key: str, tp: Any, meta: Mapping[str, Any], value: Any) -> None:
    ok = True
    choices = _choices(meta)
    if choices is not None and value not in choices:
        ok = False
    if tp in (int, float):
        if meta.get("ge") is not None and not value >= meta["ge"]:
            ok = False
        if meta.get("gt") is not None and not value > meta["gt"]:
            ok = False
        if meta.get("le") is not None and not value <= meta["le"]:
            ok = False
        if meta.get("lt") is not None and not value < meta["lt"]:
            ok = False
    if not ok:
        hint = f"allowed: {_allowed(tp, meta)}"
        # a registry can list many names: point at the one that was probably meant
        if callable(meta.get("choices")) and isinstance(value, str):
            close = did_you_mean(value, choices or ())
            if close:
                hint += f"; {close}"
        raise ConfigError(f"invalid value for '{key}': {value!r}", hint, key=key)


def _fail(key: str, value: Any, allowed: str) -> ConfigError:
    return ConfigError(f"invalid value for '{key}': {value!r}", f"allowed: {allowed}", key=key)


@functools.cache
def type_hints(cls: type) -> dict[str, Any]:
    """``typing.get_type_hints`` of a section class, resolved once: a config is built and
    written many times a run (each job's config.toml, hash and champion), and resolving the
    string annotations was a tenth of a small study's worker time."""
    return typing.get_type_hints(cls)


class _Section:
    """Mixin: type-checks, canonicalises and range-checks every field on construction."""

    SECTION: ClassVar[str] = ""

    def __post_init__(self) -> None:
        hints = type_hints(type(self))
        for f in dataclasses.fields(self):  # type: ignore[arg-type]
            key = f"{self.SECTION}.{f.name}"
            tp = hints[f.name]
            if tp not in (bool, int, float, str):
                tp = tuple
            value = _coerce(key, tp, f.metadata, getattr(self, f.name))
            _check_range(key, tp, f.metadata, value)
            object.__setattr__(self, f.name, value)
        self._check()

    def _check(self) -> None:
        """Constraints between fields of the section."""


# ---------------------------------------------------------------------------------------------
# names: suggestions for a misspelt preset, section or key


def _suggest(word: str, candidates: Sequence[str]) -> str:
    return did_you_mean(word, candidates) or "allowed: " + ", ".join(map(repr, candidates))


def _field_names(cls: type) -> set[str]:
    return {f.name for f in dataclasses.fields(cls)}


def _all_keys(sections: Mapping[str, type]) -> list[str]:
    return [f"{s}.{f.name}" for s, cls in sections.items() for f in dataclasses.fields(cls)]


def _unknown_key(key: str, source: str | None, sections: Mapping[str, type]) -> ConfigError:
    keys = _all_keys(sections)
    name = key.rsplit(".", 1)[-1]
    same_name = [k for k in keys if k.rsplit(".", 1)[-1] == name]
    if same_name:  # the key of that name in another section, however far its section's name
        hint = did_you_mean(key, same_name, cutoff=0.0)
    else:
        section = key.split(".", 1)[0]  # else a misspelt key in the right section
        names = [k for k in keys if k.startswith(section + ".")]
        hint = (did_you_mean(key, keys) or did_you_mean(key, names, cutoff=0.5)
                or "see to_toml(Config()) for all keys")
    return ConfigError(f"unknown key {key!r}", hint, key=key, source=source)
