"""
Hyperparameter checks that run before anything trains, so that a bad name or value is an error that
names it, its value and what would be valid, whether it came from Python, a Zoo YAML file or
``-params`` (the Zoo passes both as keyword arguments of the class, or of ``load`` with ``-i``).

- :func:`checked_keywords` wraps an ``__init__``: an unknown keyword is a :class:`HyperparameterError`
  with the closest valid name (``learnig_starts`` -> ``learning_starts``), not Python's bare
  ``TypeError: unexpected keyword argument``.
- :func:`require_int`, :func:`require_number`, :func:`require_bool` and :func:`require_choice` check one
  value each. A string that reads as a number gets a hint: PyYAML reads ``1e-3`` (no dot) and a quoted
  ``"1000"`` as text, and the Zoo passes text on as it is.
"""

from __future__ import annotations

import difflib
import functools
import inspect
from collections.abc import Callable, Collection, Iterable, Mapping, Sequence
from typing import Any

import numpy as np


class HyperparameterError(ValueError, TypeError):
    """
    A hyperparameter with an unknown name, or a value of the wrong type or out of range. A subclass of
    both ``ValueError`` and ``TypeError``, so code written for either (or for Python's own error on an
    unknown keyword) still catches it.
    """


def closest_name(name: str, valid: Iterable[str]) -> str | None:
    """The valid name closest to ``name`` (a typo), or None when none is close."""
    matches = difflib.get_close_matches(name, list(valid), n=1, cutoff=0.6)
    return matches[0] if matches else None


def check_names(owner: str, given: Mapping[str, Any], valid: Collection[str]) -> None:
    """
    Raise :class:`HyperparameterError` for the first key of ``given`` that is not in ``valid``.

    :param owner: what the names are for, e.g. ``"MPAC"``
    :param given: the keyword arguments as given
    :param valid: the names ``owner`` accepts
    """
    for name, value in given.items():
        if name in valid:
            continue
        public = sorted(n for n in valid if not n.startswith("_"))
        guess = closest_name(name, public)
        hint = f"did you mean {guess!r}?" if guess else f"valid names: {', '.join(public)}"
        raise HyperparameterError(f"{owner} has no hyperparameter {name!r} (given {value!r}); {hint}")


def keyword_names(function: Callable[..., Any]) -> tuple[str, ...]:
    """The names ``function`` accepts by keyword (``self`` and ``*args`` / ``**kwargs`` left out)."""
    kinds = (inspect.Parameter.POSITIONAL_OR_KEYWORD, inspect.Parameter.KEYWORD_ONLY)
    params = inspect.signature(function).parameters.values()
    return tuple(p.name for p in params if p.kind in kinds and p.name != "self")


def checked_keywords(init: Callable[..., None]) -> Callable[..., None]:
    """
    Decorate an ``__init__`` so that an unknown keyword argument raises :class:`HyperparameterError`
    naming it, its value and the closest valid name. Subclasses that forward ``**kwargs`` to it (the
    presets) get the check too.
    """
    valid = frozenset(keyword_names(init))

    @functools.wraps(init)
    def wrapper(self: Any, *args: Any, **kwargs: Any) -> None:
        check_names(type(self).__name__, kwargs, valid)
        init(self, *args, **kwargs)

    return wrapper


def _text_hint(value: Any) -> str:
    if not isinstance(value, str):
        return ""
    try:
        float(value)
    except ValueError:
        return ""
    return (
        f" (the text {value!r}, not a number: YAML reads 1e-3 without a dot, and any quoted value, as "
        "text; write 1.0e-3 or an unquoted number)"
    )


def _is_int(value: Any) -> bool:
    return isinstance(value, int | np.integer) and not isinstance(value, bool | np.bool_)


def _is_number(value: Any) -> bool:
    return isinstance(value, int | float | np.integer | np.floating) and not isinstance(
        value, bool | np.bool_
    )


def require_int(name: str, value: Any, minimum: int = 1, also: tuple[int, ...] = ()) -> None:
    """Raise :class:`HyperparameterError` unless ``value`` is an integer >= ``minimum`` or in ``also``."""
    if _is_int(value) and (value >= minimum or value in also):
        return
    valid = f"an integer >= {minimum}" + "".join(f" or {v}" for v in also)
    raise HyperparameterError(f"{name} must be {valid}, got {value!r}{_text_hint(value)}")


def require_number(
    name: str,
    value: Any,
    low: float = 0.0,
    high: float = float("inf"),
    low_open: bool = True,
    high_open: bool = False,
) -> None:
    """
    Raise :class:`HyperparameterError` unless ``value`` is a finite number in the interval from ``low``
    to ``high`` (open at an end where ``low_open`` / ``high_open``; an infinite ``high`` is no bound).
    """
    if _is_number(value) and np.isfinite(value):
        above = value > low if low_open else value >= low
        below = value < high if high_open else value <= high
        if above and below:
            return
    bounds = [f"{'>' if low_open else '>='} {low:g}"]
    if np.isfinite(high):
        bounds.append(f"{'<' if high_open else '<='} {high:g}")
    raise HyperparameterError(
        f"{name} must be a finite number {' and '.join(bounds)}, got {value!r}{_text_hint(value)}"
    )


def require_bool(name: str, value: Any) -> None:
    """Raise :class:`HyperparameterError` unless ``value`` is a bool (``"False"`` would be true)."""
    if not isinstance(value, bool | np.bool_):
        raise HyperparameterError(f"{name} must be True or False, got {value!r}")


def require_choice(name: str, value: Any, choices: Collection[Any]) -> None:
    """Raise :class:`HyperparameterError` unless ``value`` is one of ``choices``, naming the closest."""
    try:
        if value in choices:
            return
    except TypeError:  # unhashable value
        pass
    guess = (
        closest_name(value, [c for c in choices if isinstance(c, str)]) if isinstance(value, str) else None
    )
    hint = f"; did you mean {guess!r}?" if guess else ""
    raise HyperparameterError(f"{name} must be one of {tuple(choices)}, got {value!r}{hint}")


def per_component(
    name: str, spec: Any, components: Sequence[str], default: float, allow_zero: bool = False
) -> tuple[float, ...]:
    """
    One positive number per reward component from ``spec``: ``None`` (``default`` for all), a list with
    one entry per component, or a dict from component names to values (the others get ``default``, or
    the dict's ``"*"`` entry where it has one: ``{"task": 0.1, "*": 0.01}`` reads the same on every env
    that has a ``task`` component, whatever its other components are called).
    A wrong length, an unknown component name (with the valid ones) or a value that is not a positive
    finite number (non-negative with ``allow_zero``) is a :class:`HyperparameterError`.

    :param name: the hyperparameter's name, for the messages
    :param spec: what the user gave
    :param components: the reward components' names, in order
    :param default: the value of every component ``spec`` leaves out
    :param allow_zero: accept 0 (e.g. a fixed weight)
    """
    m = len(components)
    if spec is None:
        values = [default] * m
    elif isinstance(spec, Mapping):
        unknown = [key for key in spec if key not in components and key != "*"]
        if unknown:
            raise HyperparameterError(
                f"{name}={dict(spec)!r} names {unknown!r}, which are not reward components; "
                f"valid: {list(components)!r} (and '*' for every component not named)"
            )
        others = spec.get("*", default)
        values = [spec.get(component, others) for component in components]
    elif isinstance(spec, list | tuple):
        if len(spec) != m:
            raise HyperparameterError(
                f"{name}={list(spec)!r} has {len(spec)} entries, but there are {m} reward components "
                f"{list(components)!r}: give one per component, or a dict from names to values"
            )
        values = list(spec)
    else:
        raise HyperparameterError(
            f"{name} must be a list (one number per reward component) or a dict from component names "
            f"to numbers, got {spec!r}"
        )
    for component, value in zip(components, values, strict=True):
        require_number(f"{name}[{component!r}]", value, low_open=not allow_zero)
    return tuple(float(v) for v in values)
