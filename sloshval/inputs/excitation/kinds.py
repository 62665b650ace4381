"""The registry of excitation kinds, and turning a user's value into an excitation.

``KINDS`` maps every ``kind`` name a scenario's [excitation] table or a one-line spec may give
to its profile class; its order is the order ``sloshval excitations`` lists them in. ``Sum``
is no kind of its own: a list of tables or ``a + b`` makes one.
"""

from __future__ import annotations

import numpy as np

from sloshval.core.errors import InputError
from sloshval.inputs.excitation.analytic import Chirp, Harmonic, Pulse, Random, Sawtooth
from sloshval.inputs.excitation.base import Excitation, NoExcitation
from sloshval.inputs.excitation.python import Python
from sloshval.inputs.excitation.table import Table

__all__ = ["KINDS", "as_excitation", "force_array"]

KINDS: dict[str, type[Excitation]] = {
    cls.kind: cls for cls in (NoExcitation, Harmonic, Sawtooth, Chirp, Pulse, Random, Table, Python)
}


def as_excitation(obj) -> Excitation:
    """None -> NoExcitation, an Excitation -> itself, a callable of t_bar -> a ``python`` profile."""
    if obj is None:
        return NoExcitation()
    if isinstance(obj, Excitation):
        return obj
    if callable(obj):
        return Python.from_callable(obj)
    raise InputError(f"an excitation must be an Excitation, a callable of t_bar or None, got {obj!r} "
                     f"({type(obj).__name__})")


def force_array(excitation, t) -> np.ndarray:
    """(N, 2) array of (f_x, f_y) over t_bar; None is no excitation."""
    return as_excitation(excitation).force_array(t)
