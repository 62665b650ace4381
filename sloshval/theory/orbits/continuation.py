"""Pseudo-arclength continuation of F(u) = 0, F: R^(k+1) -> R^k.

A solution branch is a curve in R^(k+1). Any one component of u may be the parameter;
none is singled out by the method, which is why it passes turning points (folds), where
the parameter component of the tangent changes sign.

Each step: the tangent t (unit null vector of the k x (k+1) Jacobian, oriented to keep
t . t_prev > 0) gives a predictor u_pred = u + ds t; the corrector is Newton on

    F(u) = 0,   t . (u - u_pred) = 0

(the pseudo-arclength condition). Step control: a step whose corrector converges fast
is lengthened, a step that fails (no convergence, or a tangent that turns by more than
``max_turn`` radians, which would jump to another branch) is halved and retried; below
``ds_min`` the branch ends with ``converged = False`` and the reason.

Turning points of the parameter component are located where that tangent component changes
sign, by regula falsi (Illinois) on the step length (``Branch.turning_points``).
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass, field

import numpy as np

from sloshval.core.errors import InputError

__all__ = ["Branch", "continue_branch", "tangent", "newton_correct", "fd_jacobian"]


def fd_jacobian(F: Callable, u: np.ndarray, f0: np.ndarray | None = None, rel_step: float = 6e-6) -> np.ndarray:
    """Central-difference Jacobian of F at u (k x (k+1)); error O(rel_step^2).

    Central rather than forward differences: the fold location is only as accurate as
    the Jacobian's null vector, and forward differences would cap it near 1e-7.
    """
    u = np.asarray(u, dtype=float)
    cols = []
    for j in range(u.size):
        h = rel_step * max(1.0, abs(u[j]))
        up, um = u.copy(), u.copy()
        up[j] += h
        um[j] -= h
        cols.append((np.asarray(F(up), dtype=float) - np.asarray(F(um), dtype=float)) / (2.0 * h))
    return np.column_stack(cols)


def tangent(J: np.ndarray, previous: np.ndarray | None = None) -> np.ndarray:
    """Unit null vector of the k x (k+1) matrix J, oriented along ``previous`` if given."""
    J = np.atleast_2d(np.asarray(J, dtype=float))
    # the last right singular vector spans the null space of a full-rank k x (k+1) matrix
    _, _, vt = np.linalg.svd(J, full_matrices=True)
    t = vt[-1]
    if previous is not None and float(t @ previous) < 0.0:
        t = -t
    return t / np.linalg.norm(t)


def newton_correct(F, jac, u_pred: np.ndarray, t: np.ndarray, tol: float, max_iter: int):
    """Newton on [F(u); t.(u - u_pred)] = 0. Returns (u, iterations, converged, |F|)."""
    u = np.array(u_pred, dtype=float)
    for it in range(1, max_iter + 1):
        f = np.asarray(F(u), dtype=float)
        if not np.all(np.isfinite(f)):
            return u, it, False, float("inf")
        J = jac(u) if jac is not None else fd_jacobian(F, u, f)
        A = np.vstack([J, t[None, :]])
        rhs = -np.concatenate([f, [float(t @ (u - u_pred))]])
        try:
            du = np.linalg.solve(A, rhs)
        except np.linalg.LinAlgError:
            return u, it, False, float(np.linalg.norm(f))
        u = u + du
        if not np.all(np.isfinite(u)):
            return u, it, False, float("inf")
        if np.linalg.norm(du) <= tol * (1.0 + np.linalg.norm(u)):
            fn = float(np.linalg.norm(np.asarray(F(u), dtype=float)))
            return u, it, bool(np.isfinite(fn)), fn
    return u, max_iter, False, float(np.linalg.norm(np.asarray(F(u), dtype=float)))


@dataclass(frozen=True)
class Branch:
    """Points of a continued branch, in the order met.

    u: (N, k+1) points; tangents: (N, k+1) unit tangents; s: (N,) arclength from the
    start (sum of the chord lengths); param_index: the component treated as the
    parameter (for turning points and bounds); turning_points: (M, k+1) located folds of
    that component; converged: the branch ended by a stop rule (bounds, step count,
    closed loop), not by a failed corrector; message: why it ended.
    """

    u: np.ndarray
    tangents: np.ndarray
    s: np.ndarray
    param_index: int
    turning_points: np.ndarray
    converged: bool
    message: str
    closed: bool = False
    meta: dict = field(default_factory=dict)

    @property
    def param(self) -> np.ndarray:
        return self.u[:, self.param_index]

    def __len__(self) -> int:
        return self.u.shape[0]


def _segment_distance(q: np.ndarray, a: np.ndarray, b: np.ndarray) -> float:
    """Distance from q to the segment [a, b]."""
    ab = b - a
    L2 = float(ab @ ab)
    s = 0.0 if L2 == 0.0 else min(1.0, max(0.0, float((q - a) @ ab) / L2))
    return float(np.linalg.norm(q - (a + s * ab)))


def _locate_fold(F, jac, u0, t0, h, p, tol, max_iter, turn_tol, g_hi=None):
    """The zero of the tangent's p component between the step lengths 0 (where it is t0[p]) and h (where
    it is ``g_hi``, of the other sign), by regula falsi with the Illinois rule: each try is one corrected
    point, and the bracket shrinks superlinearly (a handful of corrections, where bisection took ~25).
    Without ``g_hi`` the first try is the midpoint."""
    def at(step):
        u, _, ok, _ = newton_correct(F, jac, u0 + step * t0, t0, tol, max_iter)
        if not ok:
            return None, None
        Ju = jac(u) if jac is not None else fd_jacobian(F, u)
        return u, tangent(Ju, t0)

    lo, hi = 0.0, h
    g_lo = float(t0[p])
    u_best = None
    side = 0
    for _ in range(60):
        if g_hi is None or not g_lo * g_hi < 0.0:
            mid = 0.5 * (lo + hi)
        else:
            mid = hi - g_hi * (hi - lo) / (g_hi - g_lo)
            if not lo < mid < hi:
                mid = 0.5 * (lo + hi)
        u, t = at(mid)
        if u is None:
            return u_best
        u_best = u
        g = float(t[p])
        if abs(g) < turn_tol or hi - lo < 1e-14 * max(1.0, h):
            return u
        if np.sign(g) == np.sign(g_lo):
            lo, g_lo = mid, g
            if side == -1 and g_hi is not None:
                g_hi *= 0.5  # Illinois: the end kept twice in a row has its value halved
            side = -1
        else:
            hi, g_hi = mid, g
            if side == 1:
                g_lo *= 0.5
            side = 1
    return u_best


def continue_branch(F: Callable, u0, jac: Callable | None = None, tangent0=None, direction: float = 1.0,
                    ds: float = 0.05, ds_min: float = 1e-6, ds_max: float = 0.5, max_steps: int = 1000,
                    param_index: int = -1, bounds: dict | None = None, tol: float = 1e-10,
                    max_newton: int = 10, fast_newton: int = 3, max_turn: float = 0.5,
                    locate_folds: bool = True, stop: Callable | None = None) -> Branch:
    """Continue the branch of F(u) = 0 through u0.

    F(u) -> (k,) array; jac(u) -> (k, k+1) (forward differences when None). ``u0`` need
    only be near the branch: it is corrected first (keeping its ``param_index``
    component fixed). ``tangent0`` and ``direction`` choose which way to go (by default
    the parameter component increases). ``bounds``: {component: (lo, hi)}: the branch
    stops where it leaves the box (the last point is on its edge). ``stop(u) -> bool``
    ends it at a user criterion. A branch that comes back to its first point stops as a
    closed loop.
    """
    u0 = np.asarray(u0, dtype=float).reshape(-1)
    if u0.size < 2 or not np.all(np.isfinite(u0)):
        raise InputError(f"`u0` must be a vector of >= 2 finite numbers, got {u0!r}")
    dim = u0.size
    p = param_index % dim
    for name, v in (("ds", ds), ("ds_min", ds_min), ("ds_max", ds_max)):
        if not (math.isfinite(v) and v > 0):
            raise InputError(f"`{name}` must be a finite number > 0, got {v!r}")
    if not ds_min <= ds <= ds_max:
        raise InputError(f"need ds_min <= ds <= ds_max, got ds_min={ds_min!r}, ds={ds!r}, ds_max={ds_max!r}")
    if int(max_steps) < 1:
        raise InputError(f"`max_steps` must be >= 1, got {max_steps!r}")
    bounds = dict(bounds or {})
    for key, (lo, hi) in bounds.items():
        if not lo < hi:
            raise InputError(f"`bounds[{key}]` must be (lo, hi) with lo < hi, got {(lo, hi)!r}")

    f0 = np.asarray(F(u0), dtype=float)
    if f0.size != dim - 1:
        raise InputError(f"F must return {dim - 1} equations for u of size {dim}, got {f0.size}")
    # correct the start with the parameter component held
    e_p = np.zeros(dim)
    e_p[p] = 1.0
    u, _, ok, fn = newton_correct(F, jac, u0, e_p, tol, 4 * max_newton)
    if not ok:
        raise RuntimeError(f"continuation: the start point does not converge onto F(u) = 0 (|F| = {fn:.3g})")
    J = jac(u) if jac is not None else fd_jacobian(F, u)
    if tangent0 is not None:
        t = tangent(J, np.asarray(tangent0, dtype=float))
    else:
        t = tangent(J, direction * e_p)
        if abs(t[p]) < 1e-12:
            t = tangent(J)
            t = t * (1.0 if direction >= 0 else -1.0)

    pts, tans, arc = [u.copy()], [t.copy()], [0.0]
    folds = []
    h = float(ds)
    message, converged, closed = f"reached max_steps={max_steps}", True, False
    rejected = 0
    for _ in range(int(max_steps)):
        while True:
            u_new, iters, ok, _ = newton_correct(F, jac, u + h * t, t, tol, max_newton)
            if ok:
                Jn = jac(u_new) if jac is not None else fd_jacobian(F, u_new)
                t_new = tangent(Jn, t)
                turn = math.acos(max(-1.0, min(1.0, float(t_new @ t))))
                if turn <= max_turn:
                    break
            rejected += 1
            h *= 0.5
            if h < ds_min:
                return Branch(u=np.array(pts), tangents=np.array(tans), s=np.array(arc), param_index=p,
                              turning_points=np.array(folds).reshape(-1, dim), converged=False,
                              message=f"step size fell below ds_min={ds_min:g} at u={u!r}: the corrector failed",
                              meta={"rejected": rejected})
        if locate_folds and np.sign(t_new[p]) != np.sign(t[p]) and t[p] != 0.0:
            uf = _locate_fold(F, jac, u, t, h, p, tol, max_newton, 1e-10, g_hi=float(t_new[p]))
            if uf is not None:
                folds.append(uf)
        chord = float(np.linalg.norm(u_new - u))
        # leaving the box: cut the last step at the boundary by linear interpolation
        out = None
        for key, (lo, hi) in bounds.items():
            k = key % dim
            if not lo <= u_new[k] <= hi:
                edge = lo if u_new[k] < lo else hi
                frac = (edge - u[k]) / (u_new[k] - u[k]) if u_new[k] != u[k] else 0.0
                out = (k, edge, frac)
                break
        if out is not None:
            k, edge, frac = out
            e_k = np.zeros(dim)
            e_k[k] = 1.0
            u_edge, _, ok, _ = newton_correct(F, jac, u + frac * (u_new - u), e_k, tol, max_newton)
            if ok:
                Je = jac(u_edge) if jac is not None else fd_jacobian(F, u_edge)
                pts.append(u_edge)
                tans.append(tangent(Je, t))
                arc.append(arc[-1] + float(np.linalg.norm(u_edge - u)))
            message = f"left the bounds of component {k} at {edge!r}"
            break
        pts.append(u_new)
        tans.append(t_new)
        arc.append(arc[-1] + chord)
        u, t = u_new, t_new
        if stop is not None and stop(u):
            message = "stopped by the user criterion"
            break
        if arc[-1] > 3.0 * h and _segment_distance(pts[0], pts[-2], u) < 0.25 * h and float(t @ tans[0]) > 0.0:
            message, closed = "closed loop: returned to the first point", True
            break
        if iters <= fast_newton:
            h = min(1.5 * h, ds_max)
        elif iters >= max_newton - 1:
            h = max(0.5 * h, ds_min)
    return Branch(u=np.array(pts), tangents=np.array(tans), s=np.array(arc), param_index=p,
                  turning_points=np.array(folds).reshape(-1, dim), converged=converged, message=message,
                  closed=closed, meta={"rejected": rejected})
