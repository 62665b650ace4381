"""Linear sloshing modes of a 2-D liquid cross-section by finite elements (P1 triangles, scipy.sparse).

The problem (linear potential theory, liquid at rest below a flat free surface F, wetted wall W)::

    laplacian(psi) = 0 in the liquid,   d psi/dn = 0 on W,   d psi/dn = kappa psi on F

is the mixed Steklov eigenproblem; omega^2 = g kappa. Its weak form, for every test function v,
``int grad(psi).grad(v) dA = kappa int_F psi v ds``, is the generalized eigenproblem

    K psi = kappa M_F psi

with K the P1 stiffness matrix of the whole section and M_F the P1 mass matrix of the free-surface
edges only (singular: interior nodes carry none of it). ``eigsh`` in shift-invert mode with a
negative shift handles both singularities: K - sigma M_F is positive definite for sigma < 0 (the
constant, kappa = 0, is the only null vector of K and M_F does not vanish on it), and ARPACK's
shift-invert mode accepts a semi-definite M.

The lateral sloshing (pendulum) mass of a mode follows from the liquid's horizontal momentum
(derivation in docs/tank.md): per unit length of a 2-D section,

    m_n / rho = kappa_n (int_F x psi_n ds)^2 / int_F psi_n^2 ds,

which for a rectangle gives back the closed form 8 a^2 tanh(pi h/a)/pi^3 of the first mode.

Meshes: a structured right-triangle mesh of a rectangle (exact geometry), and a Delaunay mesh of
the circular segment (rows of a hexagonal lattice clipped to the segment, boundary nodes on the free
surface and on the arc, the element size growing gently with depth below the free surface; the arc
is approximated by its chords, an O(h^2) geometric error, the order of P1 elements).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np
import scipy.sparse as sp
from scipy.sparse.linalg import eigsh
from scipy.spatial import Delaunay

from sloshval.core.errors import InputError

__all__ = ["Mesh", "SloshMode", "rectangle_mesh", "segment_mesh", "sloshing_modes", "first_lateral_mode",
           "segment_mode", "rectangle_mode", "SegmentResult", "SEGMENT_FILL_RANGE"]

#: fill ratios (depth / diameter) for which the circular-segment solver is offered
SEGMENT_FILL_RANGE = (0.05, 0.95)


@dataclass(frozen=True)
class Mesh:
    """P1 triangle mesh: ``nodes`` (n, 2), ``triangles`` (nt, 3) counter-clockwise, ``free_surface``
    the node indices of the free surface ordered by x (consecutive ones are the free-surface edges)."""

    nodes: np.ndarray
    triangles: np.ndarray
    free_surface: np.ndarray
    h: float  #: nominal element size

    @property
    def area(self) -> float:
        p = self.nodes[self.triangles]
        d1, d2 = p[:, 1] - p[:, 0], p[:, 2] - p[:, 0]
        return float(0.5 * np.sum(d1[:, 0] * d2[:, 1] - d1[:, 1] * d2[:, 0]))


@dataclass(frozen=True)
class SloshMode:
    """One sloshing mode of a 2-D section (lengths in the mesh's unit)."""

    kappa: float  #: eigenvalue omega^2/g [1/length]
    mass_per_rho: float  #: lateral sloshing mass per unit section length over density [length^2]
    free_surface_x: np.ndarray = field(repr=False)  #: x of the free-surface nodes
    free_surface_psi: np.ndarray = field(repr=False)  #: the mode on the free surface (max |psi| = 1)
    nodes: int = 0


def _orient(nodes: np.ndarray, tri: np.ndarray) -> np.ndarray:
    p = nodes[tri]
    d1, d2 = p[:, 1] - p[:, 0], p[:, 2] - p[:, 0]
    det = d1[:, 0] * d2[:, 1] - d1[:, 1] * d2[:, 0]
    tri = tri.copy()
    neg = det < 0
    tri[neg, 1], tri[neg, 2] = tri[neg, 2].copy(), tri[neg, 1].copy()
    return tri


def rectangle_mesh(width: float, depth: float, n: int) -> Mesh:
    """Structured mesh of [-width/2, width/2] x [-depth, 0]: cells of about depth/n, each cut into
    two right triangles along alternating diagonals; the free surface is y = 0."""
    if n < 1:
        raise InputError(f"`n` (elements across the depth) must be >= 1, got {n!r}")
    ny = int(n)
    nx = max(2, int(math.ceil(ny * width / depth)))
    xs = np.linspace(-width / 2, width / 2, nx + 1)
    ys = np.linspace(-depth, 0.0, ny + 1)
    X, Y = np.meshgrid(xs, ys)  # row j = ys[j]
    nodes = np.column_stack([X.ravel(), Y.ravel()])
    idx = np.arange((ny + 1) * (nx + 1)).reshape(ny + 1, nx + 1)
    a, b = idx[:-1, :-1], idx[:-1, 1:]
    c, d = idx[1:, 1:], idx[1:, :-1]
    flip = ((np.arange(ny)[:, None] + np.arange(nx)[None, :]) % 2).astype(bool)
    t1 = np.where(flip[..., None], np.stack([a, b, d], -1), np.stack([a, b, c], -1))
    t2 = np.where(flip[..., None], np.stack([b, c, d], -1), np.stack([a, c, d], -1))
    tri = np.concatenate([t1.reshape(-1, 3), t2.reshape(-1, 3)])
    return Mesh(nodes=nodes, triangles=_orient(nodes, tri), free_surface=idx[-1].copy(), h=depth / ny)


#: element-size growth with depth below the free surface in the segment mesh: s = h (1 + GRADING d/w),
#: at most h MAX_GROWTH (w the free surface's half-width). The mode decays below the free surface
#: (like exp(-kappa d) when the tank is nearly full), so the deep liquid needs fewer nodes.
GRADING = 0.5
MAX_GROWTH = 4.0


def segment_mesh(fill_ratio: float, h: float, radius: float = 1.0, grading: float = GRADING) -> Mesh:
    """Mesh of the liquid in a horizontal circular cylinder of ``radius`` filled to depth
    2 radius fill_ratio: element size ``h`` along the free surface, growing as h (1 + grading d/w) with
    the depth d below it (at most MAX_GROWTH h; ``grading=0`` gives a uniform mesh). The axis is the
    origin, the free surface is y = (2 fill_ratio - 1) radius."""
    R = float(radius)
    ys = (2.0 * fill_ratio - 1.0) * R
    beta = math.acos(1.0 - 2.0 * fill_ratio)  # half-angle of the wetted arc, seen from the axis
    w = R * math.sin(beta)  # half-width of the free surface

    def size(y):
        return h * np.minimum(MAX_GROWTH, 1.0 + grading * np.maximum(ys - y, 0.0) / w)

    nf = max(3, int(math.ceil(2.0 * w / h)) + 1)
    xf = np.linspace(-w, w, nf)
    # arc nodes: march along the arc (angle phi from the bottom) with the local size, then spread the
    # rounding error evenly; the ends are the free surface's end nodes
    fine = np.linspace(-beta, beta, 4001)
    density = R / size(-R * np.cos(fine))  # nodes per radian
    cum = np.concatenate([[0.0], np.cumsum(0.5 * (density[1:] + density[:-1]) * np.diff(fine))])
    na = max(3, int(math.ceil(cum[-1])) + 1)
    phi = np.interp(np.linspace(0.0, cum[-1], na), cum, fine)[1:-1]
    arc = np.column_stack([R * np.sin(phi), -R * np.cos(phi)])
    rows, y, j = [], ys - 0.5 * size(ys) * math.sqrt(3.0) / 2.0, 0
    while y > -R:
        s = float(size(y))
        xl = np.arange(-R - s, R + s, s) + 0.5 * s * (j % 2)
        row = np.column_stack([xl, np.full(len(xl), y)])
        clearance = np.minimum(ys - row[:, 1], R - np.hypot(row[:, 0], row[:, 1]))
        rows.append(row[clearance > 0.45 * s])  # keep lattice nodes clear of the boundary nodes
        y -= s * math.sqrt(3.0) / 2.0
        j += 1
    lat = np.vstack(rows) if rows else np.zeros((0, 2))
    nodes = np.vstack([np.column_stack([xf, np.full(nf, ys)]), arc, lat])
    # The free-surface nodes are collinear; Qhull would drop the inner ones from the hull. Triangulate
    # with them lifted onto a slightly convex curve (a bulge far below the element size: the Delaunay
    # choice elsewhere is unchanged), then use the true coordinates.
    lifted = nodes.copy()
    lifted[:nf, 1] += 1e-3 * (w * w - xf * xf) / R
    tri = Delaunay(lifted).simplices
    tri = _orient(nodes, tri)
    p = nodes[tri]
    d1, d2 = p[:, 1] - p[:, 0], p[:, 2] - p[:, 0]
    area = 0.5 * (d1[:, 0] * d2[:, 1] - d1[:, 1] * d2[:, 0])
    tri = tri[area > 1e-9 * h * h]
    return Mesh(nodes=nodes, triangles=tri, free_surface=np.arange(nf), h=float(h))


def _stiffness(mesh: Mesh) -> sp.csr_matrix:
    p = mesh.nodes[mesh.triangles]
    d1, d2 = p[:, 1] - p[:, 0], p[:, 2] - p[:, 0]
    area = 0.5 * (d1[:, 0] * d2[:, 1] - d1[:, 1] * d2[:, 0])
    # edge opposite each vertex; grad(lambda_i) is that edge rotated by 90 degrees over 2 area
    e = np.stack([p[:, 2] - p[:, 1], p[:, 0] - p[:, 2], p[:, 1] - p[:, 0]], axis=1)
    ke = np.einsum("tik,tjk->tij", e, e) / (4.0 * area)[:, None, None]
    t = mesh.triangles
    n = len(mesh.nodes)
    return sp.csr_matrix((ke.ravel(), (np.repeat(t, 3, axis=1).ravel(), np.tile(t, (1, 3)).ravel())),
                         shape=(n, n))


def _free_surface_mass(mesh: Mesh) -> sp.csr_matrix:
    f = mesh.free_surface
    length = np.hypot(*np.diff(mesh.nodes[f], axis=0).T)
    i, j = f[:-1], f[1:]
    n = len(mesh.nodes)
    rows = np.concatenate([i, j, i, j])
    cols = np.concatenate([i, j, j, i])
    vals = np.concatenate([length / 3.0, length / 3.0, length / 6.0, length / 6.0])
    return sp.csr_matrix((vals, (rows, cols)), shape=(n, n))


def sloshing_modes(mesh: Mesh, count: int = 3) -> list[SloshMode]:
    """The ``count`` lowest nonzero sloshing modes of the section, lowest first."""
    K = _stiffness(mesh)
    M = _free_surface_mass(mesh)
    width = float(np.ptp(mesh.nodes[mesh.free_surface, 0]))
    # shift below the constant mode (kappa = 0), well below the lowest nonzero kappa ~ 1/width
    sigma = -0.5 / width
    nf = len(mesh.free_surface)
    if count + 2 > nf:
        raise InputError(f"the mesh has {nf} free-surface nodes: too few for {count} modes (refine it)")
    # the Krylov space lives in the range of M_F (dimension nf)
    ncv = min(nf, max(2 * count + 3, 20))
    vals, vecs = eigsh(K.tocsc(), k=count + 1, M=M.tocsc(), sigma=sigma, which="LM", ncv=ncv)
    order = np.argsort(vals)
    vals, vecs = vals[order], vecs[:, order]
    x = mesh.nodes[:, 0]
    out = []
    for kappa, v in zip(vals[1:], vecs[:, 1:].T):  # vals[0] is the constant mode
        Mv = M @ v
        C = float(x @ Mv)
        N = float(v @ Mv)
        fs = v[mesh.free_surface]
        scale = fs[np.argmax(np.abs(fs))]
        out.append(SloshMode(kappa=float(kappa), mass_per_rho=float(kappa * C * C / N),
                             free_surface_x=mesh.nodes[mesh.free_surface, 0].copy(),
                             free_surface_psi=fs / scale, nodes=len(mesh.nodes)))
    if abs(vals[0]) > 1e-8 * abs(vals[1]):
        raise RuntimeError(f"sloshing eigenproblem: the lowest eigenvalue {vals[0]!r} is not the constant "
                           "mode (kappa = 0); the mesh is not connected or the shift missed")
    return out


def first_lateral_mode(mesh: Mesh, count: int = 3) -> SloshMode:
    """The lowest mode with a lateral sloshing mass (the first antisymmetric mode of a symmetric section).

    A mode whose mass is below 1e-9 of the largest among the ``count`` lowest is symmetric (it
    moves no liquid sideways) and is passed over."""
    modes = sloshing_modes(mesh, count)
    biggest = max(m.mass_per_rho for m in modes)
    for m in modes:
        if m.mass_per_rho > 1e-9 * biggest:
            return m
    raise InputError("no sloshing mode with a lateral sloshing mass among the lowest "
                     f"{count}: the section moves no liquid sideways")


def _richardson(coarse: SloshMode, fine: SloshMode, order: float = 2.0) -> tuple[float, float, float]:
    """(kappa, mass, error estimate of kappa) extrapolated from meshes of size h and h/2."""
    f = 2.0 ** order - 1.0
    kappa = fine.kappa + (fine.kappa - coarse.kappa) / f
    mass = fine.mass_per_rho + (fine.mass_per_rho - coarse.mass_per_rho) / f
    return kappa, mass, abs(fine.kappa - kappa)


@dataclass(frozen=True)
class SegmentResult:
    """First lateral mode of a section from meshes of size h and h/2, Richardson-extrapolated
    (P1 eigenvalues converge as h^2: measured in tests/tank/test_tank.py and the validation cases)."""

    kappa: float  #: omega1^2/g [1/m]
    mass_per_rho: float  #: sloshing mass per unit length over density [m^2]
    kappa_error: float  #: |kappa(h/2) - kappa|: the extrapolation's own estimate of the fine mesh's error
    h: float  #: element size of the coarse mesh [m]
    nodes: int  #: nodes of the fine mesh
    coarse: SloshMode = field(repr=False)
    fine: SloshMode = field(repr=False)


def segment_mode(fill_ratio: float, radius: float = 1.0, n: int = 16) -> SegmentResult:
    """First lateral mode of a horizontal circular cylinder filled to ``fill_ratio`` (depth/diameter).

    ``n`` sets the coarse element size: h = min(depth, free-surface half-width)/n; the fine mesh
    halves it."""
    lo, hi = SEGMENT_FILL_RANGE
    if not lo <= fill_ratio <= hi:
        raise InputError(f"fill ratio must lie in [{lo}, {hi}] for the circular-segment solver, got {fill_ratio!r}")
    depth = 2.0 * radius * fill_ratio
    half_width = radius * math.sin(math.acos(1.0 - 2.0 * fill_ratio))
    h = min(depth, half_width) / n
    coarse = first_lateral_mode(segment_mesh(fill_ratio, h, radius))
    fine = first_lateral_mode(segment_mesh(fill_ratio, h / 2.0, radius))
    kappa, mass, err = _richardson(coarse, fine)
    return SegmentResult(kappa=kappa, mass_per_rho=mass, kappa_error=err, h=h, nodes=fine.nodes,
                         coarse=coarse, fine=fine)


def rectangle_mode(width: float, depth: float, n: int = 16) -> SegmentResult:
    """First lateral mode of a rectangular section by the same solver (the closed-form check)."""
    coarse = first_lateral_mode(rectangle_mesh(width, depth, n))
    fine = first_lateral_mode(rectangle_mesh(width, depth, 2 * n))
    kappa, mass, err = _richardson(coarse, fine)
    return SegmentResult(kappa=kappa, mass_per_rho=mass, kappa_error=err, h=depth / n, nodes=fine.nodes,
                         coarse=coarse, fine=fine)
