"""The ``sttt`` engine: the paper's STTT series as a time history, and orbit starts.

``sttt_trajectory`` runs the free series (``sloshval.theory.sttt.free``), or under a forcing the theory
covers the first-order forced series of ``sloshval.theory.sttt.forced``: a lateral saw-tooth (eq. 61)
or a vertical cosine (eq. 52), undamped; the ``OrbitSpec`` picks the forced root by branch
(sign of A02/A01) and ``root``. ``orbit_initial_state`` gives the engines that integrate their
start: the series' state, or with ``start = "exact"`` the exact periodic orbit found from it
(``sloshval.theory.orbits.periodic`` for free orbits, ``sloshval.theory.orbits.forced`` for forced ones).

This module sits above the series and the orbit solvers: it imports them, none of them imports
it.
"""

from __future__ import annotations

import math

import numpy as np

from sloshval.core.errors import EngineError, InputError
from sloshval.inputs.excitation.analytic import Harmonic, Sawtooth
from sloshval.inputs.excitation.base import Excitation, NoExcitation
from sloshval.inputs.orbit import ROOT_CHOICES, OrbitSpec
from sloshval.model.params import DimensionlessParams
from sloshval.model.trajectory import Trajectory
from sloshval.theory.orbits.forced import forced_orbit
from sloshval.theory.orbits.periodic import free_orbit
from sloshval.theory.sttt.forced import forced_sttt
from sloshval.theory.sttt.free import free_sttt

__all__ = ["sttt_trajectory", "orbit_initial_state", "forced_route", "forced_root"]


_COVERED = ("the STTT engine covers no excitation (the free series, for unforced runs only), one lateral "
            "saw-tooth `sawtooth(axis=x, p0=..., a=...)` (eq. 61: sloshval.theory.sttt.forced.lateral_sttt with "
            "Omega0 = sqrt(2)/a) and one vertical cosine `harmonic(axis=y, amplitude=p0, omega=pi/a, phase=0)` "
            "(eq. 52: sloshval.theory.sttt.forced.parametric_sttt with Omega0 = sqrt(2) omega/pi), on undamped "
            "parameters")


def _not_covered(excitation, why: str) -> ValueError:
    desc = excitation.describe() if hasattr(excitation, "describe") else repr(excitation)
    return ValueError(f"`excitation` {desc} is not covered: {why}; {_COVERED}")


def forced_route(excitation):
    """What the STTT theory makes of ``excitation``: None (free) or (kind, p0, Omega0).

    * None, 'none' or a sum of `none` terms: free (None);
    * `sawtooth` on axis "x" (p0, a): ("lateral", p0, sqrt(2)/a), eq. (61) with a^2 = h0;
    * `harmonic` on axis "y" with phase 0 (amplitude p0, omega): ("parametric", p0,
      sqrt(2) omega/pi), eq. (52) f_y = p0 cos(pi t_bar/a) with a = pi/omega.

    Anything else (a sum of two forcings, the other axis, another kind, a phase, omega = 0,
    an object that is not an Excitation) raises ValueError naming what is covered.
    """
    if excitation is None or (isinstance(excitation, str) and excitation == "none"):
        return None
    if not isinstance(excitation, Excitation):
        raise _not_covered(excitation, f"it is a {type(excitation).__name__}, not a sloshval Excitation")
    terms = [t for t in excitation.terms() if not isinstance(t, NoExcitation)]
    if not terms:
        return None
    if len(terms) > 1:
        raise _not_covered(excitation, f"it adds {len(terms)} forcings and the forced series covers a single one")
    (term,) = terms
    if isinstance(term, Sawtooth):
        if term.axis != "x":
            raise _not_covered(excitation, "a vertical saw-tooth has no STTT theory (the saw-tooth load of "
                                           "section 3.5 is lateral)")
        return "lateral", float(term.p0), math.sqrt(2.0) / float(term.a)
    if isinstance(term, Harmonic):
        if term.axis != "y":
            raise _not_covered(excitation, "a lateral cosine has no STTT theory (the lateral load of section 3.5 "
                                           "is the saw-tooth p0 tau(t_bar/a))")
        if term.phase != 0.0:
            raise _not_covered(excitation, f"eq. (52) is p0 cos(pi t_bar/a) with phase 0, got phase={term.phase!r} "
                                           "(for a phase of pi give a negative amplitude)")
        if not term.omega > 0.0:
            raise _not_covered(excitation, f"omega={term.omega!r}: a constant vertical force is not the "
                                           "parametric drive of eq. (52)")
        return "parametric", float(term.amplitude), math.sqrt(2.0) * float(term.omega) / math.pi
    raise _not_covered(excitation, f"kind `{term.kind}` has no STTT theory")


def _spec(orbit_spec) -> OrbitSpec:
    return OrbitSpec.coerce(orbit_spec, "`orbit_spec`")


def _root_branch(root) -> str:
    """'in' when A02/A01 > 0, 'out' when < 0 (docs/errata.md item 8); None-like '0' when A02 = 0."""
    s = root.A01 * root.A02
    return "in" if s > 0.0 else ("out" if s < 0.0 else "0")


def _root_list(roots) -> str:
    return "; ".join(f"[{i}] A0 = ({r.A01:.6g}, {r.A02:.6g}) {_root_branch(r)}-phase" for i, r in enumerate(roots))


def _select_root(sttt, spec: OrbitSpec):
    """The root the spec picks: by branch (sign of A02/A01), then ``root``.

    The branch's roots are ordered by A01 ascending; ``root`` is "largest" or "smallest"
    (by |A01|) or an index into that order. ``root`` may be left out only when the branch
    has a single root; a tie in |A01| (the parametric pair +-A0) needs an index.
    """
    branch = spec.branch
    where = f"{sttt.kind} STTT at p0={sttt.p0!r}, Omega0={sttt.Omega0!r}"
    every = sorted(sttt.roots, key=lambda r: r.A01)
    roots = [r for r in every if _root_branch(r) == branch]
    if not roots:
        found = f"its roots are: {_root_list(every)}" if every else f"it has no nontrivial real root ({sttt.reason})"
        raise InputError(f"`orbit_spec['branch']` = {branch!r}: the {where} has no {branch}-phase root "
                         f"(in-phase: A02/A01 > 0, out-of-phase: A02/A01 < 0, docs/errata.md item 8); {found}")
    listing = (f"the {branch}-phase roots of the {where}, A01 ascending: {_root_list(roots)}; choose one with "
               f"'root': 'largest' | 'smallest' (by |A01|) or an index")
    if spec.root is None:
        if len(roots) == 1:
            return roots[0], 0
        raise InputError(f"`orbit_spec` needs 'root': {listing}")
    choice = spec.root
    if isinstance(choice, str) and choice in ROOT_CHOICES:
        size = [abs(r.A01) for r in roots]
        k = int(np.argmax(size) if choice == "largest" else np.argmin(size))
        ties = [i for i, s in enumerate(size) if i != k and abs(s - size[k]) <= 1e-9 * size[k]]
        if ties:
            raise InputError(f"`orbit_spec['root']` = {choice!r} is ambiguous: roots {[k] + ties} have the same "
                             f"|A01| = {size[k]:.6g}; {listing}")
        return roots[k], k
    if not 0 <= choice < len(roots):
        raise InputError(f"`orbit_spec['root']` must be 'largest', 'smallest' or an index 0..{len(roots) - 1}, "
                         f"got {choice!r}; {listing}")
    return roots[int(choice)], int(choice)


def _pick(params, spec: OrbitSpec, excitation):
    """(ForcedSTTT, chosen root, its index, kind) for a forcing ``excitation``."""
    route = forced_route(excitation)
    if route is None:
        raise InputError("`excitation` is none: a forced root needs a forcing (use free_sttt for the free series)")
    kind, p0, W = route
    for key in ("detuning", "amplitude"):
        if getattr(spec, key) is not None:
            raise InputError(f"`orbit_spec['{key}']` = {getattr(spec, key)!r} does not apply to a forced response: the "
                             f"{kind} forcing fixes Omega0 = {W!r}; choose the root with 'branch' and 'root'")
    if spec.Omega0 is not None and not abs(spec.Omega0 - W) <= 1e-12 * W:
        raise InputError(f"`orbit_spec['Omega0']` = {spec.Omega0!r} disagrees with the forcing, whose quarter "
                         f"period a gives Omega0 = sqrt(2)/a = {W!r}")
    if spec.order not in (None, 1):
        raise InputError(f"`orbit_spec['order']` = {spec.order!r}: the forced STTT series (sections 3.4-3.5) "
                         f"is first order only; give order = 1 or leave it out")
    sttt = forced_sttt(params, kind, p0, W)
    root, index = _select_root(sttt, spec)
    return sttt, root, index, kind


def forced_root(params: DimensionlessParams, orbit_spec: dict, excitation):
    """The ForcedRoot that ``orbit_spec`` picks for the forcing ``excitation``.

    The excitation fixes kind, p0 and Omega0 (``forced_route``); the spec keeps 'branch',
    'root' (see ``_select_root``), optionally 'Omega0' (must equal the forcing's, 1e-12
    relative), 'order' (only 1: the forced series is first order) and 'start'; 'detuning'
    and 'amplitude' are refused (the forcing fixes Omega0).
    """
    return _pick(params, _spec(orbit_spec), excitation)[1]


def _forced_trajectory(params, spec, excitation, t_end, dt_out) -> Trajectory:
    _, root, index, kind = _pick(params, spec, excitation)
    if params.delta1 != 0.0 or params.delta2 != 0.0:
        raise InputError(f"`params` carry damping (delta1={params.delta1!r}, delta2={params.delta2!r}) and the forced "
                         f"STTT series is undamped theory; {_COVERED}. Damped forced responses: "
                         f"sloshval.theory.orbits.forced.forced_orbit (general periodic shooting)")
    if not root.valid:
        raise InputError(f"the {kind} STTT root A0 = ({root.A01:.6g}, {root.A02:.6g}) is not meaningful: {root.reason}")
    tr = root.trajectory(t_end, dt_out)
    return tr.replace(excitation=excitation,
                      message=f"forced STTT order 1, {kind}, {spec.branch}-phase root {index}",
                      meta={**tr.meta, "kind": kind, "p0": root.p0, "branch": spec.branch, "root": index,
                            "a": root.a})


def sttt_trajectory(params: DimensionlessParams, orbit_spec: OrbitSpec | dict, t_end: float, dt_out: float,
                    excitation=None) -> Trajectory:
    """An STTT time history for ``sloshval run --engine sttt``.

    Free (``excitation`` None or none): ``orbit_spec`` = {"branch": "in"|"out", and one of
    "detuning", "amplitude", "Omega0"; optional "order" (1 or 2, default ``DEFAULT_ORDER``)}:
    an ``OrbitSpec`` or a dict of its fields.

    Forced (``forced_route``): a lateral saw-tooth sawtooth(axis=x, p0, a) goes to
    ``forced_sttt.lateral_sttt(params, p0, sqrt(2)/a)``, a vertical cosine harmonic(axis=y,
    amplitude=p0, omega, phase=0) to ``forced_sttt.parametric_sttt(params, p0, sqrt(2) omega/pi)``
    (eq. 52 with a = pi/omega). The spec picks one root: "branch" by the sign of A02/A01
    (docs/errata.md item 8: in-phase > 0, out-of-phase < 0), then "root": "largest" | "smallest" (by
    |A01|) or an index into the branch's roots ordered by A01 ascending; it may be left out
    only when the branch has one root. The series is first order and undamped: damped
    parameters, "order" 2, "detuning" and "amplitude" are refused. Any other excitation is
    refused with a message that names what is covered.

    "start" ("sttt" | "exact") is for the other engines (``orbit_initial_state``); the series
    itself ignores it.
    """
    spec = _spec(orbit_spec)
    if forced_route(excitation) is not None:
        return _forced_trajectory(params, spec, excitation, t_end, dt_out)
    return _free(params, spec).trajectory(t_end, dt_out)


def _free(params, spec: OrbitSpec):
    if spec.root is not None:
        raise InputError(f"`orbit_spec['root']` = {spec.root!r} chooses among forced roots; the free series has one "
                         f"solution per branch and Omega0 (leave 'root' out)")
    return free_sttt(params, spec.branch, order=spec.free_order, **spec.free_parameter)


def orbit_initial_state(params: DimensionlessParams, orbit_spec: OrbitSpec | dict, excitation=None):
    """(x0, v0) at t_bar = 0 of the orbit ``orbit_spec`` names, for the engines that integrate.

    "start" = "sttt" (default): the series' own state, the first sample of ``sttt_trajectory``
    (forced: of the chosen root; with damping the undamped root still gives the state).
    "start" = "exact": the exact periodic orbit found from the series. Free: the orbit of
    ``periodic.free_orbit`` whose x1(T/4) equals the series' x1hat (as ``sloshval nnm``).
    Forced: ``forced.forced_orbit`` started from the chosen root (undamped: odd orbit by
    quarter-period shooting; damped: general periodic shooting y(4a) = y(0)); refused when
    shooting lands on the orbit of another root.
    """
    spec = _spec(orbit_spec)
    start = spec.start

    def pair(v):
        return (float(v[0]), float(v[1]))

    if forced_route(excitation) is None:
        sol = _free(params, spec)
        if start == "sttt":
            traj = sol.trajectory(1.0, 1.0)
            return pair(traj.x[0]), pair(traj.v[0])
        orbit = free_orbit(params, spec.branch, amplitude=float(sol.amplitude[0]), stability=False)
        return pair(orbit.x0), pair(orbit.v0)
    sttt, root, index, kind = _pick(params, spec, excitation)
    if start == "sttt":
        s = root.trajectory(1.0, 1.0).state[0]
        return pair(s[:2]), pair(s[2:])
    # the wall law makes the shooting map steep: Newton from one root can converge onto another
    undamped = params.replace(delta1=0.0, delta2=0.0)
    orbit = forced_orbit(undamped, kind, root.p0, root.Omega0, guess=root, stability=False)
    if undamped != params:
        # damped: general shooting y(4a) = y(0) from the undamped orbit of the same root
        y0 = np.concatenate([orbit.x0, orbit.v0])
        try:
            orbit = forced_orbit(params, kind, root.p0, root.Omega0, guess=y0, stability=False, max_iter=20)
        except EngineError as exc:
            raise EngineError(f"orbit start 'exact': no damped periodic orbit (delta1={params.delta1!r}, "
                              f"delta2={params.delta2!r}) found from the undamped orbit of the {kind} root "
                              f"A0 = ({root.A01:.6g}, {root.A02:.6g}): {exc}; the damping may leave no response "
                              f"of this amplitude (use start = 'sttt')") from None
    nearest = min(sttt.roots, key=lambda r: min(np.linalg.norm(orbit.amplitude - r.A0),
                                                np.linalg.norm(orbit.amplitude - r.amplitude)))
    if not np.array_equal(nearest.A0, root.A0):
        raise EngineError(f"orbit start 'exact': shooting from the {kind} root A0 = ({root.A01:.6g}, {root.A02:.6g}) "
                          f"landed on the orbit of the root A0 = ({nearest.A01:.6g}, {nearest.A02:.6g}) "
                          f"(x(a) = {orbit.amplitude.tolist()}); use start = 'sttt'")
    return pair(orbit.x0), pair(orbit.v0)

