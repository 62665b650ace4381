"""Value checks shared by every constructor and parser: one wording for one mistake.

Each check takes the field's name (as the user spelt it: ```mu```, ``[run] t_end``) and the
value, and returns the value converted (float, int, a pair of floats) or raises ``InputError`` (a ``ValueError``)
naming the field, echoing the value and saying what is allowed.
"""

from __future__ import annotations

import difflib
import math
import numbers

from sloshval.core.errors import InputError

__all__ = ["finite", "positive", "pair", "integer", "choice", "show", "did_you_mean", "refuse_unknown", "apart"]


def show(value) -> str:
    """A number as a number (``1.0026``, not ``np.float64(1.0026)``), anything else as repr."""
    if isinstance(value, numbers.Real) and not isinstance(value, bool):
        try:
            return repr(float(value)) if not isinstance(value, numbers.Integral) else str(int(value))
        except (OverflowError, ValueError):
            pass
    text = repr(value)
    return text if len(text) <= 80 else text[:77] + "..."


def apart(value: float, bound: float, digits: int = 2) -> tuple[str, str]:
    """``value`` and ``bound`` written with as many significant digits (at least ``digits``, at most 17) as it
    takes for the two to read apart: an estimate of 1.04e-3 against a tolerance of 1e-3 reads "0.00104" and
    "0.001", never "0.001" and "0.001"."""
    for d in range(digits, 18):
        a, b = f"{value:.{d}g}", f"{bound:.{d}g}"
        if a != b or value == bound:
            return a, b
    return repr(value), repr(bound)


def finite(name: str, value, what: str = "") -> float:
    """``value`` as a finite float; ``what`` says what it means (shown in the message)."""
    if isinstance(value, bool) or not isinstance(value, numbers.Real):
        raise InputError(f"{name} must be a finite number{what}, got {show(value)} ({type(value).__name__})",
                         name, value)
    try:
        out = float(value)
    except OverflowError:
        out = math.inf
    if not math.isfinite(out):
        raise InputError(f"{name} must be a finite number{what}, got {show(value)}", name, value)
    return out


def positive(name: str, value, what: str = "") -> float:
    """``value`` as a finite float > 0."""
    out = finite(name, value, what)
    if not out > 0.0:
        raise InputError(f"{name} must be > 0{what}, got {show(value)}", name, value)
    return out


def pair(name: str, value) -> tuple[float, float]:
    """Two finite numbers [first, second]."""
    try:
        ok = not isinstance(value, (str, bytes)) and len(value) == 2
    except TypeError:
        ok = False
    if not ok:
        shown = show(value.tolist() if hasattr(value, "tolist") else value)
        raise InputError(f"{name} must be two finite numbers [first, second], got {shown}", name, value)
    return (finite(f"{name}[0]", value[0]), finite(f"{name}[1]", value[1]))


def integer(name: str, value, lo: int | None = None, hi: int | None = None, what: str = "") -> int:
    """An integer (not a bool, not a float) within [lo, hi]."""
    if isinstance(value, bool) or not isinstance(value, numbers.Integral):
        raise InputError(f"{name} must be an integer{what}, got {show(value)} ({type(value).__name__})", name, value)
    out = int(value)
    if (lo is not None and out < lo) or (hi is not None and out > hi):
        span = f"in [{lo}, {hi}]" if lo is not None and hi is not None else (f">= {lo}" if lo is not None
                                                                              else f"<= {hi}")
        raise InputError(f"{name} must be an integer {span}{what}, got {out}", name, out)
    return out


def choice(name: str, value, allowed) -> str:
    """One of ``allowed`` (strings)."""
    if not isinstance(value, str) or value not in allowed:
        raise InputError(f"{name} must be one of {', '.join(map(str, allowed))}, got {show(value)}", name, value)
    return value


def did_you_mean(given, allowed, *, value: bool = False, cutoff: float = 0.6) -> str:
    """The hint naming the closest allowed name, or ``""``: `` (did you mean `omega`?)`` for a key or a
    path, ``; did you mean 'scipy'?`` for a value (``value=True``: engine names, kinds, cases)."""
    close = difflib.get_close_matches(str(given), [str(a) for a in allowed], n=1, cutoff=cutoff)
    if not close:
        return ""
    return f"; did you mean {close[0]!r}?" if value else f" (did you mean `{close[0]}`?)"


def refuse_unknown(where: str, table, allowed, what: str = "key") -> None:
    """Refuse the first key of ``table`` not in ``allowed``: ``[run]: unknown key `t_edn` (did you mean
    `t_end`?); allowed: ...`` (an `InputError` naming the key)."""
    allowed = list(allowed)
    for key in table:
        if key not in allowed:
            raise InputError(f"{where}: unknown {what} `{key}`{did_you_mean(key, allowed)}; allowed: "
                             f"{', '.join(map(str, allowed))}", f"{where} {key}", key)
