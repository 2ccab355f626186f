"""Finite elements for a free-free, non-uniform Euler-Bernoulli beam and axial bar.

Vehicle-agnostic: the functions take a mesh, piecewise-linear coefficient tables
and point-mass arrays, and return matrices.  Nothing here knows what a missile,
a thrust or a gimbal is; the loads a thrusted vehicle needs (a geometric
stiffness for any axial-force distribution, a lateral end force proportional to
a sensed slope) are written as generic beam loads.

Discretisation
--------------
Lateral deflection w(x): Hermite cubic elements, two degrees of freedom per node
(w, dw/dx), so w and its slope are continuous.  Axial displacement u(x):
quadratic Lagrange elements (nodes at the element ends and midpoint).  Every
coefficient is linear between its stations and every station and point mass is
a node, so within an element EI, m and EA are linear polynomials; the
element integrals below are then polynomials of degree <= 7 and the 4-point
Gauss-Legendre rule (exact to degree 7) integrates them exactly.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import dataclass
from functools import cached_property
from typing import Any

import numpy as np

from stabmap.numerics.threads import hold_new_libraries

__all__ = [
    "BarMatrices",
    "BeamMatrices",
    "PiecewiseLinear",
    "PointMasses",
    "assemble_bar",
    "assemble_beam",
    "bar_axial_force",
    "bar_free_free_frequencies",
    "beam_free_free_modes",
    "beam_static_deflection",
    "load_fraction_ahead",
    "load_linear_algebra",
    "refined_mesh",
    "refine_until_converged",
]

def _linalg() -> Any:
    """scipy.linalg, imported on first use: case validation imports this module
    (through the parameter schema) and should not pay scipy's start-up."""
    import scipy.linalg

    hold_new_libraries()  # scipy's own OpenBLAS, loaded now, inside a limit
    return scipy.linalg


def load_linear_algebra() -> None:
    """Import the eigensolver's library now (scipy.linalg), not at first use.

    For a caller about to start threads that will need it: loaded by two
    threads at once inside the one-thread BLAS limit, scipy's OpenBLAS kept
    two threads (docs/reliability.md, section 3).
    """
    _linalg()


#: Gauss-Legendre points per element: exact to polynomial degree 7 (see module notes).
GAUSS_ORDER = 4


@dataclass(frozen=True)
class PiecewiseLinear:
    """A function linear between ascending ``stations`` (values at them).

    Attributes
    ----------
    stations
        Abscissae, shape (s,), ascending, s >= 2 [m].
    values
        Function values there, shape (s,) [any unit].
    """

    stations: np.ndarray
    values: np.ndarray

    def __call__(self, x: np.ndarray) -> np.ndarray:
        """Values at ``x`` (any shape), linear between stations."""
        return np.interp(np.asarray(x, dtype=float), self.stations, self.values)

    def integral(self, x: np.ndarray) -> np.ndarray:
        """∫ from stations[0] to x of the function (exact, piecewise quadratic), any shape."""
        x = np.asarray(x, dtype=float)
        s, v = np.asarray(self.stations, float), np.asarray(self.values, float)
        widths = np.diff(s)
        cumulative = np.r_[0.0, np.cumsum(0.5 * widths * (v[:-1] + v[1:]))]
        index = np.clip(np.searchsorted(s, x, side="right") - 1, 0, len(s) - 2)
        offset = x - s[index]
        slope = (v[index + 1] - v[index]) / widths[index]
        return cumulative[index] + v[index] * offset + 0.5 * slope * offset**2


@dataclass(frozen=True)
class PointMasses:
    """Concentrated masses on the beam axis.

    Attributes
    ----------
    position
        Stations x_k, shape (k,) [m].
    mass
        Masses m_k, shape (k,) [kg], >= 0.
    rotary_inertia
        Rotary inertias J_k about the lateral axis through x_k, shape (k,) [kg m²].
    """

    position: np.ndarray
    mass: np.ndarray
    rotary_inertia: np.ndarray

    @classmethod
    def none(cls) -> PointMasses:
        """No point mass."""
        empty = np.zeros(0)
        return cls(empty, empty, empty)


def refined_mesh(length: float, breakpoints: Sequence[float] | np.ndarray,
                 elements: int) -> np.ndarray:
    """Nodes on [0, length] with a node at every breakpoint, about ``elements`` elements.

    Parameters
    ----------
    length
        Beam length [m].
    breakpoints
        Stations that must be nodes (coefficient stations, point masses) [m].
    elements
        Target element count; each interval between breakpoints gets
        ``ceil(elements · width / length)`` equal elements (at least one).

    Returns
    -------
    numpy.ndarray
        Ascending nodes, first 0, last ``length`` [m].
    """
    points = np.unique(np.r_[0.0, np.asarray(breakpoints, dtype=float), length])
    points = points[(points >= 0.0) & (points <= length)]
    pieces = [points[:1]]
    for a, b in zip(points[:-1], points[1:], strict=True):
        count = max(1, int(np.ceil(elements * (b - a) / length - 1e-9)))
        pieces.append(np.linspace(a, b, count + 1)[1:])
    return np.concatenate(pieces)


def _hermite(s: np.ndarray, h: np.ndarray, derivative: int) -> np.ndarray:
    """Hermite cubic shape functions d^k N/dx^k at local s in [0, 1], shape s.shape + (4,).

    ``h`` broadcasts against ``s`` (element lengths).  DOF order (w_a, w'_a, w_b, w'_b).
    """
    s = np.asarray(s, dtype=float)
    h = np.broadcast_to(np.asarray(h, dtype=float), s.shape)
    if derivative == 0:
        n = [1 - 3 * s**2 + 2 * s**3, h * (s - 2 * s**2 + s**3), 3 * s**2 - 2 * s**3,
             h * (-(s**2) + s**3)]
    elif derivative == 1:
        n = [(-6 * s + 6 * s**2) / h, 1 - 4 * s + 3 * s**2, (6 * s - 6 * s**2) / h,
             -2 * s + 3 * s**2]
    elif derivative == 2:
        n = [(-6 + 12 * s) / h**2, (-4 + 6 * s) / h, (6 - 12 * s) / h**2, (-2 + 6 * s) / h]
    else:
        raise ValueError(f"derivative: expected 0, 1 or 2, got {derivative}")
    return np.stack(n, axis=-1)


def _locate(nodes: np.ndarray, x: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Element index and local coordinate s of each x (x = length falls in the last)."""
    x = np.asarray(x, dtype=float)
    element = np.clip(np.searchsorted(nodes, x, side="right") - 1, 0, len(nodes) - 2)
    s = (x - nodes[element]) / (nodes[element + 1] - nodes[element])
    return element, s


@dataclass(frozen=True)
class BeamMatrices:
    """Assembled Hermite finite-element matrices of a free-free beam.

    Attributes
    ----------
    nodes
        Mesh nodes, shape (e+1,) [m]; DOFs are (w_0, w'_0, w_1, w'_1, ...).
    mass
        Consistent mass matrix including point masses and their rotary
        inertia, shape (d, d), d = 2(e+1) [kg, kg m, kg m²].
    stiffness
        Bending stiffness ∫ EI v'' w'' dx, shape (d, d) [N m, N, N/m].
    gauss_points, gauss_weights
        Quadrature abscissae and weights, shape (e, GAUSS_ORDER) [m].
    curvature_root
        √(EI(x_q) w_q) N_i''(x_q) at the Gauss points, shape (e, GAUSS_ORDER, 4)
        [N^1/2 m^1/2 per unit DOF]: the rows of the stiffness factor
        (:attr:`stiffness_factor`).
    """

    nodes: np.ndarray
    mass: np.ndarray
    stiffness: np.ndarray
    gauss_points: np.ndarray
    gauss_weights: np.ndarray
    curvature_root: np.ndarray

    @property
    def size(self) -> int:
        """Number of degrees of freedom d."""
        return 2 * len(self.nodes)

    def _element_dofs(self) -> np.ndarray:
        first = 2 * np.arange(len(self.nodes) - 1)
        return first[:, None] + np.arange(4)[None, :]

    def geometric(self, axial_force: np.ndarray) -> np.ndarray:
        """∫ P v' w' dx for an axial force P given at the Gauss points, shape (d, d).

        Parameters
        ----------
        axial_force
            P at :attr:`gauss_points`, shape (e, q) or (n, e, q) for a batch [N].

        Returns
        -------
        numpy.ndarray
            Shape (d, d) or (n, d, d) [N/m, N, N m].
        """
        h = np.diff(self.nodes)
        s = (self.gauss_points - self.nodes[:-1, None]) / h[:, None]
        slope = _hermite(s, h[:, None], 1)  # (e, q, 4)
        load = np.asarray(axial_force, dtype=float)
        weighted = load * self.gauss_weights
        element = np.einsum("...eq,eqi,eqj->...eij", weighted, slope, slope)
        return _scatter(element, self._element_dofs(), self.size)

    @cached_property
    def stiffness_factor(self) -> np.ndarray:
        """G with K = Gᵀ G: one row per Gauss point, shape (e·GAUSS_ORDER, d), read-only.

        Row (element, q) holds √(EI w_q) N''(x_q) in the element's DOF columns,
        so ‖G v‖² = Σ_q w_q EI (v'')² = ∫ EI v''² dx = vᵀ K v: the same
        quadrature as :attr:`stiffness` (equal to it to rounding, 2e-16 of
        its largest entry).  G carries K's information without squaring its
        condition number (∝ element count⁴); see :func:`beam_free_free_modes`.
        """
        elements, order, _ = self.curvature_root.shape
        out = np.zeros((elements * order, self.size))
        columns = np.repeat(self._element_dofs(), order, axis=0)
        np.put_along_axis(out, columns, self.curvature_root.reshape(-1, 4), axis=1)
        out.flags.writeable = False  # computed once, shared by every caller
        return out

    @cached_property
    def stiffness_triangle(self) -> np.ndarray:
        """R, upper triangular with RᵀR = GᵀG (G = Q R), shape (d, d), read-only.

        Householder QR of G one element at a time (Lawson & Hanson's
        sequential banded least squares): the two rows of the previous
        block's triangle that reach only the shared node are stacked on the
        element's GAUSS_ORDER rows, and the 4 columns of the element's DOFs
        are triangularised; the first two rows are final.  Orthogonal
        transformations only, so backward stable like a dense QR of G, in
        O(e) instead of O(e·d²) (21 ms against 180 ms at 480 elements).
        """
        elements = self.curvature_root.shape[0]
        out = np.zeros((self.size, self.size))
        carry = np.zeros((2, 4))
        for element in range(elements):
            block = np.vstack([carry, self.curvature_root[element]])
            triangle = np.asarray(np.linalg.qr(block, mode="r"))
            first = 2 * element
            out[first:first + 2, first:first + 4] = triangle[:2]
            carry = np.zeros((2, 4))
            carry[:, :2] = triangle[2:4, 2:]
        out[-2:, -2:] = carry[:, :2]
        out.flags.writeable = False  # the modes and the static deflection both use it
        return out

    def rows(self, x: np.ndarray, derivative: int = 0) -> np.ndarray:
        """Interpolation rows r with r @ dofs = d^k w/dx^k at x, shape x.shape + (d,)."""
        x = np.asarray(x, dtype=float)
        element, s = _locate(self.nodes, x.ravel())
        h = np.diff(self.nodes)[element]
        values = _hermite(s, h, derivative)
        out = np.zeros((x.size, self.size))
        columns = 2 * element[:, None] + np.arange(4)[None, :]
        np.put_along_axis(out, columns, values, axis=1)
        return out.reshape(x.shape + (self.size,))


def _scatter(element: np.ndarray, dofs: np.ndarray, size: int) -> np.ndarray:
    """Sum element matrices (..., e, k, k) into global (..., size, size)."""
    lead = element.shape[:-3]
    out = np.zeros(lead + (size * size,))
    flat = (dofs[:, :, None] * size + dofs[:, None, :]).ravel()
    values = element.reshape(lead + (-1,))
    for index in np.ndindex(*lead):
        out[index] = np.bincount(flat, weights=values[index], minlength=size * size)
    return out.reshape(lead + (size, size))


def _gauss(nodes: np.ndarray, order: int) -> tuple[np.ndarray, np.ndarray]:
    t, w = np.polynomial.legendre.leggauss(order)
    h = np.diff(nodes)
    points = nodes[:-1, None] + 0.5 * (t[None, :] + 1.0) * h[:, None]
    weights = 0.5 * w[None, :] * h[:, None]
    return points, weights


def _node_index(nodes: np.ndarray, x: np.ndarray) -> np.ndarray:
    """Index of the node at each x; every x must be a node (to 1e-12 relative)."""
    x = np.asarray(x, dtype=float)
    index = np.argmin(np.abs(nodes[None, :] - x[:, None]), axis=1) if x.size else \
        np.zeros(0, dtype=int)
    if x.size and np.any(np.abs(nodes[index] - x) > 1e-12 * max(1.0, float(nodes[-1]))):
        raise ValueError("point masses must sit on mesh nodes (use refined_mesh)")
    return index


def assemble_beam(nodes: np.ndarray, bending_stiffness: PiecewiseLinear,
                  mass_per_length: PiecewiseLinear,
                  point_masses: PointMasses | None = None) -> BeamMatrices:
    """Mass and bending-stiffness matrices of a free-free Euler-Bernoulli beam.

    Parameters
    ----------
    nodes
        Mesh from :func:`refined_mesh` (a node at every station and point mass) [m].
    bending_stiffness
        EI(x) [N m²].
    mass_per_length
        m(x) [kg/m].
    point_masses
        Concentrated masses (translational mass and rotary inertia), on nodes.

    Returns
    -------
    BeamMatrices

    Notes
    -----
    Weak form of ``(EI w'')'' + m ẅ = f``: with test functions v,

        ∫ EI v'' w'' dx + ∫ m v ẅ dx + Σ_k (m_k v_k ẅ_k + J_k v'_k ẅ'_k) = ∫ v f dx;

    the free ends need no constraint (natural conditions EI w'' = (EI w'')' = 0).
    The rotary inertia of the beam itself (∫ ρI v' ẅ') is not included.
    """
    nodes = np.asarray(nodes, dtype=float)
    points, weights = _gauss(nodes, GAUSS_ORDER)
    h = np.diff(nodes)
    s = (points - nodes[:-1, None]) / h[:, None]
    value = _hermite(s, h[:, None], 0)
    curvature = _hermite(s, h[:, None], 2)
    ei = bending_stiffness(points) * weights
    mm = mass_per_length(points) * weights
    dofs = 2 * np.arange(len(nodes) - 1)[:, None] + np.arange(4)[None, :]
    size = 2 * len(nodes)
    stiffness = _scatter(np.einsum("eq,eqi,eqj->eij", ei, curvature, curvature), dofs, size)
    mass = _scatter(np.einsum("eq,eqi,eqj->eij", mm, value, value), dofs, size)
    if point_masses is not None and point_masses.position.size:
        index = _node_index(nodes, point_masses.position)
        np.add.at(mass, (2 * index, 2 * index), point_masses.mass)
        np.add.at(mass, (2 * index + 1, 2 * index + 1), point_masses.rotary_inertia)
    # symmetric by construction; remove the rounding asymmetry of the scatter
    return BeamMatrices(nodes=nodes, mass=0.5 * (mass + mass.T),
                        stiffness=0.5 * (stiffness + stiffness.T),
                        gauss_points=points, gauss_weights=weights,
                        curvature_root=np.sqrt(ei)[..., None] * curvature)


def load_fraction_ahead(x: np.ndarray, mass_per_length: PiecewiseLinear,
                        point_masses: PointMasses | None = None) -> np.ndarray:
    """Fraction of the total mass between x = 0 and x (point masses at < x included).

    Parameters
    ----------
    x
        Stations, any shape, off the point-mass stations [m].
    mass_per_length, point_masses
        As :func:`assemble_beam`.

    Returns
    -------
    numpy.ndarray
        p(x) = (∫₀ˣ m dξ + Σ_{x_k < x} m_k) / M_total [-], shape x.shape.

    Notes
    -----
    Under a constant end force T at the far end the free body accelerates
    rigidly at T/M_total and the compressive axial force is P(x) = T p(x):
    the force that accelerates what lies ahead of the section.  p jumps by
    m_k/M_total at each point mass.
    """
    x = np.asarray(x, dtype=float)
    stations = mass_per_length.stations
    ahead = mass_per_length.integral(x)
    total = float(mass_per_length.integral(np.asarray(stations[-1])))
    if point_masses is not None and point_masses.position.size:
        ahead = ahead + np.sum(point_masses.mass * (point_masses.position < x[..., None]),
                               axis=-1)
        total += float(np.sum(point_masses.mass))
    return ahead / total


def beam_free_free_modes(beam: BeamMatrices, count: int,
                         rigid: np.ndarray | None = None) -> tuple[np.ndarray, np.ndarray]:
    """Lowest ``count`` elastic free-free modes (ω² and mass-normalised shapes).

    Parameters
    ----------
    beam
        Assembled matrices.
    count
        Number of elastic modes (the two rigid-body modes are excluded).
    rigid
        The rigid-body DOF vectors, shape (d, 2); default translation and
        rotation about x = 0.

    Returns
    -------
    omega_sq, shapes
        ω² ascending, shape (count,) [rad²/s²]; shapes (d, count) with
        shapesᵀ M shapes = I [kg^-1/2 units], w > 0 at the first node.

    Notes
    -----
    ``K φ = ω² M φ`` with K = GᵀG (:attr:`BeamMatrices.stiffness_factor`)
    and M = L Lᵀ (Cholesky) is the singular value decomposition

        A = R L⁻ᵀ = U Σ Vᵀ,   ω = σ,   φ = L⁻ᵀ v,

    where G = Q R (R square, RᵀR = K) and v are the right singular vectors:
    ‖A z‖ = ‖G L⁻ᵀ z‖ and ‖z‖ = ‖φ‖_M.  The error of a singular vector is
    ~eps·σ_max/(σ gap) = eps·√(ω²_max)/(ω₂ − ω₁), against
    eps·ω²_max/(ω₂² − ω₁²) for a generalised eigensolver on (K, M), which
    grows like K's condition number (∝ element count⁴): at 240 elements
    the eigensolver's first-mode slopes erred by 3e-7 to 4e-6 depending on
    the BLAS kernel, these by 2e-9 (docs/models/structure.md).  The rigid
    modes are G's null space: their two singular values (~eps·σ_max, 1e-12
    to 1e-11 of ω₁ measured) are dropped and the elastic vectors
    M-orthogonalised against ``rigid``; a Rayleigh-Ritz step with the
    projected stiffness (G V)ᵀ(G V) (never formed from K) gives ω² (equal
    to σ² to 1e-11) and exact M-orthonormality.
    """
    if rigid is None:
        rigid = rigid_modes(beam.nodes)
    linalg = _linalg()
    count = min(count, beam.size - rigid.shape[1])
    root = beam.stiffness_triangle
    lower = linalg.cholesky(beam.mass, lower=True, check_finite=False)
    scaled = linalg.solve_triangular(lower, root.T, lower=True, check_finite=False).T
    _, _, right = linalg.svd(scaled, check_finite=False, lapack_driver="gesdd")
    # singular values descend: the last rows are the rigid pair, then ω₁, ω₂, ...
    chosen = right[::-1][rigid.shape[1]: rigid.shape[1] + count].T
    vectors = linalg.solve_triangular(lower, chosen, lower=True, trans="T",
                                      check_finite=False)
    rigid_mass = beam.mass @ rigid
    vectors = vectors - rigid @ np.linalg.solve(rigid.T @ rigid_mass, rigid_mass.T @ vectors)
    values, shapes = _rayleigh_ritz(beam.stiffness_factor, beam.mass, vectors)
    # a deterministic sign (LAPACK's is not): deflection at the first node > 0; a
    # free end is never a node of a free-free mode
    return values, shapes * np.where(shapes[0] < 0.0, -1.0, 1.0)


def beam_static_deflection(beam: BeamMatrices, load: np.ndarray) -> np.ndarray:
    """A deflection u with K u = load, for a self-equilibrated ``load``.

    Parameters
    ----------
    beam
        Assembled matrices.
    load
        Nodal load vector, shape (d,) [N, N m], with no resultant force or
        moment (orthogonal to the rigid modes).

    Returns
    -------
    u
        Shape (d,) [m, rad]: the particular solution with the last node's
        deflection and slope zero.  A free-free deflection differs from it by
        a rigid motion, which callers remove.

    Notes
    -----
    K = RᵀR with R upper triangular (:attr:`BeamMatrices.stiffness_triangle`).
    Its last two rows vanish on the first d − 2 columns, so the last node
    held gives K₁₁ = R₁₁ᵀ R₁₁ and two triangular solves.  A self-equilibrated
    load needs no reaction there, so the last two rows of K u = load hold
    too.  The error is about eps·cond(R₁₁) = eps·√cond(K₁₁), against
    eps·cond(K) for a solve with K itself (∝ element count⁴; docs/models/
    structure.md, "Mode shapes and slopes").
    """
    linalg = _linalg()
    root = beam.stiffness_triangle[:-2, :-2]
    inner = linalg.solve_triangular(root, load[:-2], trans="T", check_finite=False)
    out = np.zeros(beam.size)
    out[:-2] = linalg.solve_triangular(root, inner, check_finite=False)
    return out


def _rayleigh_ritz(factor: np.ndarray, mass: np.ndarray,
                   vectors: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Eigenpairs of (GᵀG, M) in span(vectors), mass-normalised.

    The projected stiffness is the Gram matrix (G V)ᵀ(G V) of the computed
    curvatures G v, not Vᵀ K V, which carries the rounding of the assembled
    K (~eps·ω²_max, absolute).
    """
    image = factor @ vectors
    k = image.T @ image
    m = vectors.T @ mass @ vectors
    values, small = _linalg().eigh(0.5 * (k + k.T), 0.5 * (m + m.T))
    return values, vectors @ small


def rigid_modes(nodes: np.ndarray) -> np.ndarray:
    """Rigid translation (w = 1) and rotation (w = x) as DOF vectors, shape (d, 2)."""
    size = 2 * len(nodes)
    out = np.zeros((size, 2))
    out[0::2, 0] = 1.0
    out[0::2, 1] = nodes
    out[1::2, 1] = 1.0
    return out


# --------------------------------------------------------------------------
# Axial bar
# --------------------------------------------------------------------------


def _lagrange2(s: np.ndarray, h: np.ndarray, derivative: int) -> np.ndarray:
    """Quadratic Lagrange shape functions (end a, midpoint, end b), shape s.shape + (3,)."""
    s = np.asarray(s, dtype=float)
    h = np.broadcast_to(np.asarray(h, dtype=float), s.shape)
    if derivative == 0:
        n = [2 * (s - 0.5) * (s - 1), -4 * s * (s - 1), 2 * s * (s - 0.5)]
    else:
        n = [(4 * s - 3) / h, (-8 * s + 4) / h, (4 * s - 1) / h]
    return np.stack(n, axis=-1)


@dataclass(frozen=True)
class BarMatrices:
    """Quadratic-element matrices of a free-free bar in axial motion.

    Attributes
    ----------
    nodes
        Element end nodes, shape (e+1,) [m]; DOFs are the end nodes and midpoints,
        ordered along x (d = 2e + 1).
    mass, stiffness
        Shape (d, d) [kg], [N/m]; point masses on the diagonal of their node.
    mass_per_length, point_masses
        The data the matrices came from (for the axial-force recovery).
    """

    nodes: np.ndarray
    mass: np.ndarray
    stiffness: np.ndarray
    mass_per_length: PiecewiseLinear
    point_masses: PointMasses

    @cached_property
    def modal(self) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Elastic modes of the bar for an end force with inertia relief (computed once).

        Returns ω_n² (d−1,), mass-normalised shapes (d, d−1) M-orthogonal to the
        rigid translation, and the modal loads φ_nᵀ (e_end − M 1/M_total): the
        end force minus the rigid-body inertia it drives (whose share of the
        axial force is exactly the rigid fraction p(x)).
        """
        size = self.mass.shape[0]
        translation = np.ones(size)
        total = float(translation @ self.mass @ translation)
        q, _ = np.linalg.qr((self.mass @ translation)[:, None], mode="complete")
        complement = q[:, 1:]
        k = complement.T @ self.stiffness @ complement
        m = complement.T @ self.mass @ complement
        values, vectors = _linalg().eigh(0.5 * (k + k.T), 0.5 * (m + m.T))
        shapes = complement @ vectors
        end = np.zeros(size)
        end[-1] = 1.0
        return values, shapes, shapes.T @ (end - self.mass @ translation / total)

    def values(self, u: np.ndarray, x: np.ndarray) -> np.ndarray:
        """Displacement field u(x) from DOFs u (..., d) at stations x, shape (..., x.size)."""
        element, s = _locate(self.nodes, np.asarray(x, float).ravel())
        shape = _lagrange2(s, np.diff(self.nodes)[element], 0)
        columns = 2 * element[:, None] + np.arange(3)[None, :]
        return np.einsum("...pk,pk->...p", u[..., columns], shape)


def assemble_bar(nodes: np.ndarray, axial_stiffness: PiecewiseLinear,
                 mass_per_length: PiecewiseLinear,
                 point_masses: PointMasses | None = None) -> BarMatrices:
    """Mass and stiffness of a free-free non-uniform bar (quadratic elements).

    Notes
    -----
    Weak form of ``(EA u')' − m ü = 0`` with free ends:
    ``∫ EA v' u' + ∫ m v ü + Σ m_k v_k ü_k = end forces``.  Integrands of
    degree <= 5: the 4-point rule is exact.
    """
    nodes = np.asarray(nodes, dtype=float)
    point_masses = point_masses or PointMasses.none()
    points, weights = _gauss(nodes, GAUSS_ORDER)
    h = np.diff(nodes)
    s = (points - nodes[:-1, None]) / h[:, None]
    value = _lagrange2(s, h[:, None], 0)
    slope = _lagrange2(s, h[:, None], 1)
    dofs = 2 * np.arange(len(nodes) - 1)[:, None] + np.arange(3)[None, :]
    size = 2 * len(nodes) - 1
    ea = axial_stiffness(points) * weights
    mm = mass_per_length(points) * weights
    stiffness = _scatter(np.einsum("eq,eqi,eqj->eij", ea, slope, slope), dofs, size)
    mass = _scatter(np.einsum("eq,eqi,eqj->eij", mm, value, value), dofs, size)
    if point_masses.position.size:
        index = 2 * _node_index(nodes, point_masses.position)
        np.add.at(mass, (index, index), point_masses.mass)
    return BarMatrices(nodes=nodes, mass=0.5 * (mass + mass.T),
                       stiffness=0.5 * (stiffness + stiffness.T),
                       mass_per_length=mass_per_length, point_masses=point_masses)


def bar_free_free_frequencies(bar: BarMatrices, count: int) -> np.ndarray:
    """Lowest ``count`` elastic axial circular frequencies ω_L [rad/s] (rigid mode excluded)."""
    return np.sqrt(np.maximum(bar.modal[0][:count], 0.0))


def bar_axial_force(bar: BarMatrices, frequency: np.ndarray, x: np.ndarray) -> np.ndarray:
    """Compressive axial-force shape Φ(x) of the bar driven by an end force at x = length.

    Parameters
    ----------
    bar
        From :func:`assemble_bar`.
    frequency
        Circular forcing frequencies Ω, shape (n,) [rad/s]; 0 gives the rigid limit.
    x
        Stations, any shape, off point-mass stations [m].

    Returns
    -------
    numpy.ndarray
        Φ, shape (n,) + x.shape [-], Φ(length) = 1: the amplitude of the axial
        force per unit amplitude of the end force F cos Ωt.  inf where Ω is an
        axial natural frequency (to 1e-12 relative; the steady response does
        not exist there).

    Notes
    -----
    Steady response of ``(EA u')' = m ü`` with N(0) = 0 and the end force at
    ``length``: ``(K − Ω² M) û = e_end`` gives û, and the force in a section is
    the inertia of everything ahead of it, ``Φ(x) = −Ω² (∫₀ˣ m û dξ +
    Σ_{x_k<x} m_k û_k)`` (no derivative of û is taken, so Φ converges like û).
    û is split into the rigid translation −e/(M Ω²), whose share is exactly
    p(x), and an elastic part M-orthogonal to it, expanded in all the discrete
    elastic modes of :attr:`BarMatrices.modal` (exact, and one eigensolution
    serves every frequency).
    As Ω → 0, Φ → the rigid-body fraction of :func:`load_fraction_ahead`; for a
    uniform bar Φ = sin(kx)/sin(kl) with k = Ω √(m/EA) (Beal 1965, Eq. 8).
    """
    frequency = np.atleast_1d(np.asarray(frequency, dtype=float))
    x = np.asarray(x, dtype=float)
    flat = x.ravel()
    rigid = load_fraction_ahead(flat, bar.mass_per_length, bar.point_masses)
    values, shapes, load = bar.modal
    # Φ = p − Ω² R u_e with u_e = Σ_n φ_n (φ_nᵀ f)/(ω_n² − Ω²): the exact
    # solution of the discrete elastic system, in its own modes
    ahead = _inertia_ahead_operator(bar, flat) @ shapes  # (p, modes)
    with np.errstate(divide="ignore", invalid="ignore"):
        response = load[None, :] / (values[None, :] - frequency[:, None] ** 2)
        out = rigid[None, :] - frequency[:, None] ** 2 * (response @ ahead.T)
    natural = np.sqrt(np.maximum(values, 0.0))
    resonant = np.any(np.abs(natural[None, :] - frequency[:, None])
                      <= 1e-12 * natural[None, :], axis=1)
    out[resonant] = np.inf
    return out.reshape(frequency.shape + x.shape)


def _inertia_ahead_operator(bar: BarMatrices, x: np.ndarray) -> np.ndarray:
    """R with R û = ∫₀ˣ m û dξ + Σ_{x_k<x} m_k û_k at stations x, shape (p, d).

    Whole elements before x from the element integrals ∫ m N_k (exact), the
    element containing x by a 4-point rule on [x_a, x] (degree 3: exact).
    """
    size = bar.mass.shape[0]
    element, s = _locate(bar.nodes, x)
    h = np.diff(bar.nodes)
    element_dofs = 2 * np.arange(len(h))[:, None] + np.arange(3)[None, :]
    per_element = np.zeros((len(h), size))
    np.put_along_axis(per_element, element_dofs, _element_mass_weights(bar), axis=1)
    before = np.vstack([np.zeros(size), np.cumsum(per_element, axis=0)])[element]
    t, w = np.polynomial.legendre.leggauss(GAUSS_ORDER)
    sub_s = 0.5 * (t[None, :] + 1.0) * s[:, None]  # (p, q) local coordinates
    sub_x = bar.nodes[element][:, None] + sub_s * h[element][:, None]
    sub_w = 0.5 * w[None, :] * s[:, None] * h[element][:, None]
    sub_shape = _lagrange2(sub_s, h[element][:, None], 0)  # (p, q, 3)
    partial = np.einsum("pq,pqk->pk", bar.mass_per_length(sub_x) * sub_w, sub_shape)
    operator = before
    np.add.at(operator, (np.arange(x.size)[:, None], 2 * element[:, None]
                         + np.arange(3)[None, :]), partial)
    points = bar.point_masses
    if points.position.size:
        index = 2 * _node_index(bar.nodes, points.position)
        ahead = points.mass * (points.position < x[:, None])  # (p, k)
        for column, values in zip(index, ahead.T, strict=True):
            operator[:, column] += values
    return operator


def _element_mass_weights(bar: BarMatrices) -> np.ndarray:
    """∫_element m N_k dx for each element and local shape k, shape (e, 3)."""
    points, weights = _gauss(bar.nodes, GAUSS_ORDER)
    h = np.diff(bar.nodes)
    s = (points - bar.nodes[:-1, None]) / h[:, None]
    shape = _lagrange2(s, h[:, None], 0)
    return np.einsum("eq,eqk->ek", bar.mass_per_length(points) * weights, shape)


# --------------------------------------------------------------------------
# Convergence under refinement
# --------------------------------------------------------------------------


@dataclass(frozen=True)
class Convergence:
    """Outcome of :func:`refine_until_converged`.

    Attributes
    ----------
    level
        The refinement level whose result is returned.
    values
        Result at that level.
    change
        Largest relative change from the previous level.
    history
        (level, values) of every level evaluated, in order.
    converged
        True if ``change < rtol`` before the last level allowed.
    """

    level: int
    values: np.ndarray
    change: float
    history: tuple[tuple[int, np.ndarray], ...]
    converged: bool


def refine_until_converged(evaluate: Callable[[int], np.ndarray], levels: Sequence[int],
                           rtol: float = 1e-5) -> Convergence:
    """Evaluate at increasing refinement levels until results change < ``rtol`` relative.

    Parameters
    ----------
    evaluate
        ``evaluate(level) -> array`` of the reported quantities (any shape,
        the same at every level; NaN entries must be NaN at both levels).
    levels
        Increasing levels to try (element counts, mode counts, ...).
    rtol
        Largest relative change max |a − b| / |b| accepted between two levels.

    Returns
    -------
    Convergence
        The first level whose change from the previous one is below ``rtol``
        (or the last level, with ``converged`` False).
    """
    history: list[tuple[int, np.ndarray]] = []
    change = np.inf
    for level in levels:
        values = np.asarray(evaluate(level), dtype=float)
        if history:
            previous = history[-1][1]
            both = np.isfinite(values) & np.isfinite(previous)
            if np.array_equal(np.isfinite(values), np.isfinite(previous)):
                scale = np.maximum(np.abs(values[both]), np.finfo(float).tiny)
                change = float(np.max(np.abs(values[both] - previous[both]) / scale,
                                      initial=0.0))
            else:
                change = np.inf
        history.append((level, values))
        if change < rtol:
            return Convergence(level, values, change, tuple(history), True)
    return Convergence(history[-1][0], history[-1][1], change, tuple(history), False)
