"""A user's own excitation: ``python``, a function of t_bar returning (f_x, f_y).

The target is 'package.module:function' (imported) or 'file.py:function' (loaded from the
file); whatever goes wrong while importing or calling the user's code, ``sys.exit`` included,
is reported as that target's error in one line.
"""

from __future__ import annotations

import importlib
import importlib.util
import math
import os
from collections.abc import Callable
from dataclasses import dataclass
from typing import ClassVar, final

from sloshval.core.checks import show
from sloshval.core.errors import InputError
from sloshval.inputs.excitation.base import Excitation, internal_field, spec_field, validate_fields

__all__ = ["Python"]


def _load_target(target: str) -> Callable:
    module_name, sep, attr = target.rpartition(":")
    if not sep or not module_name or not attr:
        raise InputError(f"`python.target` must read 'package.module:function' (or 'file.py:function'), got {target!r}")
    try:
        if module_name.endswith(".py"):
            spec = importlib.util.spec_from_file_location(f"_sloshval_target_{abs(hash(module_name))}", module_name)
            if spec is None or spec.loader is None or not os.path.isfile(module_name):
                raise ImportError(f"no file {module_name!r}")
            module = importlib.util.module_from_spec(spec)
            spec.loader.exec_module(module)
        else:
            module = importlib.import_module(module_name)
    except (Exception, SystemExit) as exc:  # any failure while importing the user's module is a bad target
        raise InputError(f"`python.target` {target!r}: module {module_name!r} does not import: "
                         f"{_failure(exc)}") from None
    obj = module
    for part in attr.split("."):
        if not hasattr(obj, part):
            raise InputError(f"`python.target` {target!r}: module {module_name!r} has no attribute {attr!r}")
        obj = getattr(obj, part)
    if not callable(obj):
        raise InputError(f"`python.target` {target!r} is not callable ({type(obj).__name__})")
    return obj


def _failure(exc: BaseException) -> str:
    """What went wrong in the user's code, in one line (a SystemExit says so: it is no crash of ours)."""
    if isinstance(exc, SystemExit):
        return f"it called sys.exit({exc.code!r})"
    text = " ".join(str(exc).split())
    return f"{type(exc).__name__}: {text[:200]}" if text else type(exc).__name__


def python_peaks(excitation) -> list[tuple[str, float]]:
    """(target, largest |force| it returned so far) of each python term of ``excitation``: named in the error of
    a run that overflowed, so that the user's function is not left out of it."""
    terms = excitation.terms() if excitation is not None and hasattr(excitation, "terms") else ()
    return [(t.target, t.__dict__.get("peak", 0.0)) for t in terms if isinstance(t, Python)]


def _two_numbers(target: str, t, value) -> tuple[float, float]:
    try:
        fx, fy = value
        fx, fy = float(fx), float(fy)
    except (TypeError, ValueError):
        raise InputError(f"`python.target` {target!r} must return two numbers (fx, fy), got {show(value)} "
                         f"at t_bar={float(t)!r}") from None
    if not (math.isfinite(fx) and math.isfinite(fy)):
        raise InputError(f"`python.target` {target!r} returned non-finite ({fx!r}, {fy!r}) at t_bar={float(t)!r}")
    return fx, fy


@final
@dataclass(frozen=True)
class Python(Excitation):
    """A user's own function of t_bar returning the dimensionless (f_x, f_y).

    ``target`` is 'package.module:function' (imported) or 'file.py:function' (loaded from the
    file; relative to the scenario's folder). The function is called once at t_bar = 0 on
    construction to check that it answers two finite numbers.
    """

    kind: ClassVar[str] = "python"
    target: str = spec_field("'package.module:function' or 'file.py:function'", "string")
    function: Callable | None = internal_field(default=None)

    def __post_init__(self):
        validate_fields(self)
        fn = self.function if self.function is not None else _load_target(self.target)
        if not callable(fn):
            raise InputError(f"`python.function` must be callable, got {fn!r}")
        object.__setattr__(self, "function", fn)
        self._call(0.0)

    def __reduce__(self):
        """A target loaded from a file lives in a module no other process can import by name: a sweep's
        process-pool worker (or a Dask worker) loads the target again instead of unpickling the function."""
        if self.target.rpartition(":")[0].endswith(".py"):
            return (type(self), (self.target,))
        return super().__reduce__()

    @classmethod
    def from_callable(cls, fn: Callable) -> Python:
        name = f"{getattr(fn, '__module__', '?')}:{getattr(fn, '__qualname__', repr(fn))}"
        return cls(target=name, function=fn)

    def _call(self, t: float) -> tuple[float, float]:
        try:
            value = self.function(t)
        except (Exception, SystemExit) as exc:  # sys.exit() in the user's function is the user's error too
            raise InputError(f"`python.target` {self.target!r} failed at t_bar={float(t)!r}: "
                             f"{_failure(exc)}") from None
        fx, fy = _two_numbers(self.target, t, value)
        peak = max(abs(fx), abs(fy))
        if peak > self.__dict__.get("peak", 0.0):  # kept for the message of a run that fails (``python_peaks``)
            object.__setattr__(self, "peak", peak)
        return fx, fy

    def force(self, t: float) -> tuple[float, float]:
        return self._call(t)
