"""Plugin arguments checked against their annotations, in one place for every plugin.

A plugin states what it accepts in its signature (``batch_size: PositiveInt``,
``mode: Literal["a", "b"]``); the core checks every config key against that before the
plugin is built, so a bad value is one paragraph naming the key, its value and the
expected type, never a traceback from inside the plugin. Plugins keep only the checks an
annotation cannot say (relations between arguments, files that must exist).

The constrained types below are plain ``typing.Annotated`` aliases with pydantic
constraints, and ``Ge``/``Gt``/``Le``/``Lt`` make others (``Annotated[int, Ge(10)]``), so a
plugin needs no import of pydantic itself.
"""

from __future__ import annotations

import dataclasses
import functools
import inspect
import math
import types
import typing
from collections.abc import Callable, Collection, Mapping
from typing import Annotated, Any

from annotated_types import Ge, Gt, Le, Lt
from pydantic import ConfigDict, Field, TypeAdapter, ValidationError

from robossl.errors import ConfigError

__all__ = [
    "FiniteFloat",
    "Ge",
    "Gt",
    "Le",
    "Lt",
    "NonNegativeFloat",
    "NonNegativeInt",
    "PositiveFloat",
    "PositiveInt",
    "Probability",
    "check_kwargs",
    "describe",
    "validated",
]

PositiveInt = Annotated[int, Field(gt=0)]
NonNegativeInt = Annotated[int, Field(ge=0)]
FiniteFloat = Annotated[float, Field(allow_inf_nan=False)]
PositiveFloat = Annotated[float, Field(gt=0, allow_inf_nan=False)]
NonNegativeFloat = Annotated[float, Field(ge=0, allow_inf_nan=False)]
Probability = Annotated[float, Field(ge=0, le=1)]

_CONFIG = ConfigDict(arbitrary_types_allowed=True)


def check_kwargs(
    target: Callable, kwargs: Mapping[str, Any], where: str, injected: Collection[str] = ()
) -> dict[str, Any]:
    """``kwargs`` checked (and converted, e.g. list -> tuple) against ``target``'s signature.

    Args:
        target: a class (its ``__init__`` is read) or a function. A parameter annotated
            with a dataclass takes a nested mapping (one config node of settings), checked
            key by key against the dataclass's fields and built into it.
        kwargs: the keyword arguments a config node gives.
        where: the config key of the node (``"dataset"``, ``"evaluators.ggik.accuracy"``), for
            the messages.
        injected: arguments the core fills in later, not required of ``kwargs``.

    Raises:
        ConfigError: an unknown key (with close names), a missing required argument, or a
            value that does not fit its annotation.
    """
    params = _parameters(target)
    if params is None:
        return dict(kwargs)
    _check_names(params, kwargs, where, injected)
    hints = _hints(target)
    checked = {}
    for name, value in kwargs.items():
        annotation = hints.get(name)
        if annotation is None:
            checked[name] = value
        elif _is_settings(annotation) and isinstance(value, Mapping):
            checked[name] = annotation(**check_kwargs(annotation, value, _key(where, name)))
        else:
            checked[name] = _check_value(annotation, value, where, name)
    return checked


def _is_settings(annotation: Any) -> bool:
    """Whether an annotation is a dataclass: one nested config node of related settings.

    Its keys are checked like a plugin's own (close names for a typo, each value against
    its field's annotation, the message naming ``where.name.key``), then it is built.
    """
    return isinstance(annotation, type) and dataclasses.is_dataclass(annotation)


def validated(func: Callable) -> Callable:
    """Decorator: check a public function's arguments with the same rules as config keys."""
    signature = inspect.signature(func)

    @functools.wraps(func)
    def wrapper(*args: Any, **kwargs: Any) -> Any:
        bound = signature.bind(*args, **kwargs)
        hints = _hints(func)
        for name, value in bound.arguments.items():
            if name in hints and signature.parameters[name].kind not in _VARIADIC:
                _check_value(hints[name], value, func.__qualname__, name, convert=False)
        return func(*args, **kwargs)

    return wrapper


def describe(annotation: Any) -> str:
    """A short human spelling of an annotation: ``int > 0``, ``'a' | 'b'``, ``float | None``."""
    origin = typing.get_origin(annotation)
    if origin is Annotated:
        base, *extras = typing.get_args(annotation)
        bounds = [text for extra in extras for text in _bounds(extra)]
        return f"{describe(base)} ({', '.join(bounds)})" if bounds else describe(base)
    if origin is typing.Literal:
        return " | ".join(repr(a) for a in typing.get_args(annotation))
    if origin in (typing.Union, types.UnionType):
        return " | ".join(describe(a) for a in typing.get_args(annotation))
    if annotation is type(None):
        return "None"
    args = typing.get_args(annotation)
    if isinstance(origin, type) and args:
        inner = ", ".join("..." if a is Ellipsis else describe(a) for a in args)
        return f"{origin.__name__}[{inner}]"
    if isinstance(annotation, type):
        return annotation.__name__
    return str(annotation).replace("typing.", "").replace("collections.abc.", "")


_VARIADIC = (inspect.Parameter.VAR_POSITIONAL, inspect.Parameter.VAR_KEYWORD)


def _key(where: str, name: str) -> str:
    return f"{where}.{name}" if where else name


def _parameters(target: Callable) -> dict[str, inspect.Parameter] | None:
    try:
        params = dict(inspect.signature(target).parameters)
    except (TypeError, ValueError):
        return None
    return params


def _check_names(
    params: dict[str, inspect.Parameter],
    kwargs: Mapping[str, Any],
    where: str,
    injected: Collection[str] = (),
):
    import difflib

    accepts_any = any(p.kind is inspect.Parameter.VAR_KEYWORD for p in params.values())
    named = [n for n, p in params.items() if p.kind not in _VARIADIC]
    unknown = [k for k in kwargs if k not in params]
    if unknown and not accepts_any:
        key = unknown[0]
        close = difflib.get_close_matches(key, named, n=3, cutoff=0.6)
        hint = (
            f" Did you mean {' or '.join(f'`{_key(where, c)}`' for c in close)}?" if close else ""
        )
        owner = f"of `{where}`" if where else "of the run"
        raise ConfigError(
            f"`{_key(where, key)}` is not a key {owner}.{hint} Its keys are: "
            f"{', '.join(named) or '(none)'}."
        )
    missing = [
        n
        for n, p in params.items()
        if p.default is inspect.Parameter.empty
        and p.kind not in _VARIADIC
        and n not in kwargs
        and n not in injected
    ]
    if missing:
        raise ConfigError(
            f"`{where}` lacks the required argument(s) {', '.join(missing)}. Set them in its "
            f"config file or on the command line (`{_key(where, missing[0])}=...`)."
        )


@functools.cache
def _adapter(annotation: Any) -> TypeAdapter | None:
    """A pydantic adapter of the annotation; None when pydantic cannot check it.

    Types with a config of their own (dataclasses, models) refuse an outer config; other
    classes are checked with ``isinstance`` (``arbitrary_types_allowed``).
    """
    for config in (_CONFIG, None):
        try:
            return TypeAdapter(annotation, config=config)
        except Exception:
            continue
    return None


def _check_value(annotation: Any, value: Any, where: str, name: str, convert: bool = True) -> Any:
    try:
        adapter = _adapter(annotation)
    except TypeError:  # unhashable annotation object
        adapter = None
    if adapter is None:
        if isinstance(annotation, type) and not isinstance(value, annotation):
            _fail(annotation, value, where, name, f"got a {type(value).__name__}")
        return value
    if isinstance(value, bool) and _numeric(annotation):
        _fail(annotation, value, where, name, "a boolean is not a number")
    try:
        checked = adapter.validate_python(value)
    except ValidationError as exc:
        _fail(annotation, value, where, name, _first_error(exc))
    return checked if convert else value


def _fail(annotation: Any, value: Any, where: str, name: str, why: str) -> typing.NoReturn:
    shown = "nan" if isinstance(value, float) and math.isnan(value) else repr(value)
    raise ConfigError(
        f"`{_key(where, name)}={shown}` is invalid: {why}. Expected {describe(annotation)}. "
        f"Fix that value in the override or config file."
    )


def _first_error(exc: ValidationError) -> str:
    error = exc.errors(include_url=False)[0]
    location = ".".join(str(p) for p in error.get("loc", ()))
    message = str(error.get("msg", "invalid value"))
    return f"{message} (at {location})" if location else message


def _numeric(annotation: Any) -> bool:
    """Whether an annotation is a plain int or float (possibly constrained or optional)."""
    origin = typing.get_origin(annotation)
    if origin is Annotated:
        return _numeric(typing.get_args(annotation)[0])
    if origin in (typing.Union, types.UnionType):
        args = [a for a in typing.get_args(annotation) if a is not type(None)]
        return bool(args) and all(_numeric(a) for a in args)
    return annotation in (int, float)


@functools.cache
def _hints(target: Callable) -> dict[str, Any]:
    """Resolved annotations of a function or of a class's ``__init__`` (extras kept).

    Parameters whose annotation cannot be resolved (names imported only for type checking)
    are left out, and so stay unchecked.
    """
    func = target.__init__ if isinstance(target, type) else target
    try:
        return typing.get_type_hints(func, include_extras=True)
    except Exception:
        pass
    raw = getattr(func, "__annotations__", {})
    namespace = getattr(inspect.unwrap(func), "__globals__", {})
    hints = {}
    for name, text in raw.items():
        try:
            hints[name] = eval(text, namespace) if isinstance(text, str) else text  # noqa: S307
        except Exception:
            continue
    return hints


def _bounds(extra: Any) -> list[str]:
    """``> 0``, ``<= 1``, ``finite`` from a pydantic FieldInfo's constraints."""
    texts = []
    for item in getattr(extra, "metadata", [extra]):
        for attr, symbol in (("gt", ">"), ("ge", ">="), ("lt", "<"), ("le", "<=")):
            bound = getattr(item, attr, None)
            if bound is not None:
                texts.append(f"{symbol} {bound}")
        if getattr(item, "allow_inf_nan", None) is False:
            texts.append("finite")
    return texts
