"""Independent NumPy/SciPy references for the flexarm tests (docs/theory.md).

Nothing here calls flexarm's physics. The only thing the arm reference takes
from flexarm is the mode shapes φ_j(x) and their derivatives (through a
``shape(x, derivative)`` callable such as ``arm.modes(i).shape``); the shapes
themselves are verified separately in test_modes.py (boundary conditions,
orthonormality, frequencies against the finite-element solve below).

Contents
  1. clamped_free_roots, frequency_equation_scaled: the frequency equation of docs/theory.md §5.
  2. fe_beam_frequencies: Hermite-cubic finite elements of a clamped beam with a tip body.
  3. fe_arm_frequencies: finite elements of the straight arm, joints locked or free.
  4. ArmReference: kinematics (§3), mass matrix, h, G and energies (§4) by
     complex-step differentiation and Gauss–Legendre quadrature.
  5. rigid_two_link: the textbook rigid 2R arm, written out by hand.
  6. fe_spring_root_beam_frequencies: the beam of 2. on a rotational root spring
     (an elastic joint, docs/theory.md §21), motor held or free.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Callable, Sequence

import numpy as np
import scipy.linalg
import scipy.optimize
import scipy.sparse
import scipy.sparse.linalg

# ---------------------------------------------------------------------------
# 1. Frequency equation (docs/theory.md §5)
# ---------------------------------------------------------------------------


def frequency_equation_scaled(lam, mu: float = 0.0, eta: float = 0.0):
    """docs/theory.md §5 frequency equation in λ = βl, divided by cosh λ and by
    (1 + μλ + ηλ³ + μηλ⁴) so that it stays O(1) for every λ, μ, η.

    Written from the unscaled formula with cos λ cosh λ / cosh λ = cos λ and
    sinh/cosh = tanh; the positive factor does not move the sign changes.
    """
    lam = np.asarray(lam, dtype=float)
    c, s = np.cos(lam), np.sin(lam)
    sech = 1.0 / np.cosh(lam)  # underflows to 0 gracefully, never overflows
    t = np.tanh(lam)
    f = (
        sech
        + c
        - mu * lam * (s - c * t)
        - eta * lam**3 * (s + c * t)
        + mu * eta * lam**4 * (sech - c)
    )
    return f / (1.0 + mu * lam + eta * lam**3 + mu * eta * lam**4)


def frequency_roots_scan(count: int, mu: float = 0.0, eta: float = 0.0, step: float = 1e-3):
    """First `count` roots of the frequency equation by a dense sign-change scan
    of frequency_equation_scaled and Brent refinement (independent of flexarm)."""
    roots: list[float] = []
    lo = 1e-9
    while len(roots) < count:
        hi = lo + 50.0
        grid = np.arange(lo, hi + step, step)
        f = frequency_equation_scaled(grid, mu, eta)
        idx = np.nonzero(np.sign(f[:-1]) * np.sign(f[1:]) < 0)[0]
        for k in idx:
            roots.append(
                scipy.optimize.brentq(
                    frequency_equation_scaled, grid[k], grid[k + 1], args=(mu, eta), xtol=1e-15, rtol=8.9e-16
                )
            )
        lo = grid[-1]
    return np.array(roots[:count])


def sign_change_brackets(lam_max: float, mu: float, eta: float, step: float = 1e-3):
    """Intervals [a, b] ⊂ (0, lam_max] on which frequency_equation_scaled changes sign."""
    grid = np.arange(1e-9, lam_max, step)
    grid = np.append(grid, lam_max)
    f = frequency_equation_scaled(grid, mu, eta)
    idx = np.nonzero(np.sign(f[:-1]) * np.sign(f[1:]) < 0)[0]
    return np.stack([grid[idx], grid[idx + 1]], axis=1)


def clamped_free_roots(count: int) -> np.ndarray:
    """Roots of 1 + cos λ cosh λ = 0 (cantilever), from cos λ + sech λ = 0 by
    Brent's method on the brackets [(k − 1/2)π − 1, (k − 1/2)π + 1]."""
    g = lambda x: math.cos(x) + 1.0 / math.cosh(x)  # noqa: E731
    out = []
    for k in range(1, count + 1):
        c = (k - 0.5) * math.pi
        out.append(scipy.optimize.brentq(g, c - 1.0 if k > 1 else 1.0, c + 1.0, xtol=1e-15, rtol=8.9e-16))
    return np.array(out)


# ---------------------------------------------------------------------------
# 2. Finite-element beam (Euler–Bernoulli, Hermite cubics, consistent mass)
# ---------------------------------------------------------------------------


def beam_element(length: float, rho: float, EI: float):
    """Stiffness and consistent mass matrices of one Hermite-cubic beam element,
    DOFs (w_a, w_a', w_b, w_b') (e.g. Przemieniecki, Theory of Matrix Structural
    Analysis, §11; Cook et al., Concepts and Applications of FEA, §16.3)."""
    h = length
    k = (EI / h**3) * np.array(
        [
            [12.0, 6 * h, -12.0, 6 * h],
            [6 * h, 4 * h * h, -6 * h, 2 * h * h],
            [-12.0, -6 * h, 12.0, -6 * h],
            [6 * h, 2 * h * h, -6 * h, 4 * h * h],
        ]
    )
    m = (rho * h / 420.0) * np.array(
        [
            [156.0, 22 * h, 54.0, -13 * h],
            [22 * h, 4 * h * h, 13 * h, -3 * h * h],
            [54.0, 13 * h, 156.0, -22 * h],
            [-13 * h, -3 * h * h, -22 * h, 4 * h * h],
        ]
    )
    return k, m


def _assembled_beam(length: float, rho: float, EI: float, elements: int, n_dof: int):
    """K, M (n_dof × n_dof, n_dof >= 2 (elements + 1)) of a uniform Hermite beam of `elements`
    elements in the first 2 (elements + 1) coordinates (w, w' per node), the rest zero."""
    K = np.zeros((n_dof, n_dof))
    M = np.zeros((n_dof, n_dof))
    ke, me = beam_element(length / elements, rho, EI)
    for e in range(elements):
        s = slice(2 * e, 2 * e + 4)
        K[s, s] += ke
        M[s, s] += me
    return K, M


def lowest_modes(K, M, count, shift=-1.0):
    """The `count` lowest eigenpairs of K v = ω² M v (K symmetric positive
    semi-definite, M positive definite, both banded) by shift-invert Lanczos
    about `shift` < 0 with a sparse LU (scipy.sparse.linalg.eigsh). Avoids dense
    multithreaded LAPACK, which is slow on a loaded CI machine."""
    Ks, Ms = scipy.sparse.csc_matrix(K), scipy.sparse.csc_matrix(M)
    w2, V = scipy.sparse.linalg.eigsh(Ks, k=count, M=Ms, sigma=shift, which="LM", tol=0.0)
    order = np.argsort(w2)
    return w2[order], V[:, order]


def fe_beam_frequencies(
    length: float,
    rho: float,
    EI: float,
    tip_mass: float = 0.0,
    tip_inertia: float = 0.0,
    elements: int = 200,
    count: int = 6,
) -> np.ndarray:
    """Natural frequencies [rad/s] of a clamped beam with a tip mass and tip
    rotary inertia: `elements` Hermite-cubic elements, clamp at node 0, tip body
    lumped on the last node's (w, w') DOFs.

    The eigenvectors come from lowest_modes; the frequencies are their Rayleigh
    quotients with the strain energy summed element by element (∫EI w''² of the
    linear curvature). Eigenvalues from the assembled K carry a round-off error
    of about eps·ω_max²/ω² (1e-7 relative at 400 elements with dense eigh); the
    Rayleigh quotient is insensitive to it (error quadratic in the vector's).
    """
    h = length / elements
    K, M = _assembled_beam(length, rho, EI, elements, 2 * (elements + 1))
    M[-2, -2] += tip_mass
    M[-1, -1] += tip_inertia
    _, V = lowest_modes(K[2:, 2:], M[2:, 2:], count)
    V = np.vstack([np.zeros((2, count)), V])
    w, r = V[0::2], V[1::2]
    dw = w[1:] - w[:-1]
    ca = (6.0 * dw - h * (4.0 * r[:-1] + 2.0 * r[1:])) / h**2  # w'' at the element's ends
    cb = (-6.0 * dw + h * (2.0 * r[:-1] + 4.0 * r[1:])) / h**2
    strain = EI * np.sum(h * (ca * ca + ca * cb + cb * cb) / 3.0, axis=0)
    kinetic = np.einsum("ik,ij,jk->k", V, M, V)
    return np.sqrt(strain / kinetic)


def fe_beam_frequencies_extrapolated(length, rho, EI, tip_mass=0.0, tip_inertia=0.0, elements=200, count=6):
    """Richardson extrapolation of fe_beam_frequencies from `elements` and
    2·`elements` (the eigenvalue error of Hermite cubics is O(h⁴))."""
    w1 = fe_beam_frequencies(length, rho, EI, tip_mass, tip_inertia, elements, count) ** 2
    w2 = fe_beam_frequencies(length, rho, EI, tip_mass, tip_inertia, 2 * elements, count) ** 2
    return np.sqrt((16.0 * w2 - w1) / 15.0)


# ---------------------------------------------------------------------------
# 3. Finite-element model of the straight arm (docs/theory.md §5 end)
# ---------------------------------------------------------------------------


def fe_arm_matrices(
    links: Sequence[tuple[float, float, float]],
    hubs: Sequence[tuple[float, float]],
    payload: tuple[float, float] = (0.0, 0.0),
    joints: str = "locked",
    elements_per_link: int = 40,
):
    """Transverse-only FE model of the straight arm (q = 0).

    links: (length, rho, EI) each; hubs: (mass, inertia) each, hubs[i] at joint i
    (hub 0's mass is on the base and does not move); payload (mass, inertia).
    locked: base clamped, slope continuous across the joints.
    free: base pinned (w = 0, slope free), each joint a hinge: separate slope
    DOFs on the two sides of a joint; hub i's inertia on the distal (link i) side,
    i.e. the rotation of link i's frame at its joint.
    Returns (K, M) with the constrained DOFs removed, the kept DOF indices, the
    total DOF count and the elements as (h, EI, DOF indices) for _strain_energy.
    """
    if joints not in ("locked", "free"):
        raise ValueError("joints must be 'locked' or 'free'")
    n = len(links)
    ne = elements_per_link
    n_nodes = n * ne + 1
    # DOF numbering: transverse displacements of every node first, then slopes.
    w_idx = lambda i, k: i * ne + k  # noqa: E731
    if joints == "locked":
        n_rot = n_nodes
        rot_idx = lambda i, k: n_nodes + i * ne + k  # noqa: E731
    else:
        n_rot = n * (ne + 1)
        rot_idx = lambda i, k: n_nodes + i * (ne + 1) + k  # noqa: E731
    n_dof = n_nodes + n_rot
    K = np.zeros((n_dof, n_dof))
    M = np.zeros((n_dof, n_dof))
    for i, (l, rho, EI) in enumerate(links):
        ke, me = beam_element(l / ne, rho, EI)
        for e in range(ne):
            d = [w_idx(i, e), rot_idx(i, e), w_idx(i, e + 1), rot_idx(i, e + 1)]
            K[np.ix_(d, d)] += ke
            M[np.ix_(d, d)] += me
    for i, (mh, jh) in enumerate(hubs):
        if i >= 1:
            M[w_idx(i, 0), w_idx(i, 0)] += mh
        M[rot_idx(i, 0), rot_idx(i, 0)] += jh
    mp, jp = payload
    M[w_idx(n - 1, ne), w_idx(n - 1, ne)] += mp
    M[rot_idx(n - 1, ne), rot_idx(n - 1, ne)] += jp
    fixed = [w_idx(0, 0)]
    if joints == "locked":
        fixed.append(rot_idx(0, 0))
    keep = np.setdiff1d(np.arange(n_dof), fixed)
    elements = [
        (links[i][0] / ne, links[i][2], [w_idx(i, e), rot_idx(i, e), w_idx(i, e + 1), rot_idx(i, e + 1)])
        for i in range(n)
        for e in range(ne)
    ]
    return K[np.ix_(keep, keep)], M[np.ix_(keep, keep)], keep, n_dof, elements


def _strain_energy(V, elements):
    """Σ_e ∫EI w''² dx of the columns of V (full DOF vectors), element by element:
    the Hermite curvature is linear in an element, w''(a) = ca, w''(b) = cb."""
    total = 0.0
    for h, EI, (wa, ra, wb, rb) in elements:
        dw = V[wb] - V[wa]
        ca = (6.0 * dw - h * (4.0 * V[ra] + 2.0 * V[rb])) / h**2
        cb = (-6.0 * dw + h * (2.0 * V[ra] + 4.0 * V[rb])) / h**2
        total = total + EI * h * (ca * ca + ca * cb + cb * cb) / 3.0
    return total


def fe_arm_frequencies(links, hubs, payload=(0.0, 0.0), joints="locked", elements_per_link=40, count=4):
    """Natural frequencies [Hz] of the straight arm from fe_arm_matrices. For
    joints="free" the n zero roots of the mechanism are dropped. As in
    fe_beam_frequencies, the frequencies are the Rayleigh quotients of eigh's
    eigenvectors with the strain energy summed element by element."""
    K, M, keep, n_dof, elements = fe_arm_matrices(links, hubs, payload, joints, elements_per_link)
    skip = len(links) if joints == "free" else 0
    w2, V = lowest_modes(K, M, skip + count)
    if skip:
        # the mechanism roots must really be (numerically) zero
        assert np.all(np.abs(w2[:skip]) < 1e-6 * w2[skip]), w2[: skip + 1]
    V = V[:, skip:]
    full = np.zeros((n_dof, V.shape[1]))
    full[keep] = V
    kinetic = np.einsum("ik,ij,jk->k", V, M, V)
    return np.sqrt(_strain_energy(full, elements) / kinetic) / (2.0 * math.pi)


# ---------------------------------------------------------------------------
# 4. Assumed-mode arm: kinematics, M, h, G and energies by complex step
# ---------------------------------------------------------------------------

COMPLEX_STEP = 1e-30


@dataclass
class ArmSpec:
    """Plain parameters of an arm (SI). shapes[i] is None for a rigid link or a
    callable shape(x, derivative) -> (m_i, len(x)), e.g. arm.modes(i).shape."""

    lengths: list[float]
    rhos: list[float]
    rigidities: list[float]
    modes: list[int]
    hub_masses: list[float]
    hub_inertias: list[float]
    payload_mass: float = 0.0
    payload_inertia: float = 0.0
    gravity: tuple[float, float] = (0.0, 0.0)
    shapes: list[Callable | None] = field(default_factory=list)
    # docs/theory.md §8: the axial coordinate of a point shortens to
    # x − ½ δᵀH(x)δ, H_jk(x) = ∫_0^x φ_j' φ_k' ds (computed here by its own quadrature).
    geometric_stiffening: bool = False
    # docs/theory.md §19 (the exact level; implies the shortening above): the
    # next frame and the tip bodies turn by asin(w'(l)), and the bending energy
    # is ½∫EI w''²/(1 − w'²) dx (by this reference's own quadrature).
    exact_geometry: bool = False


class ArmReference:
    """Reference evaluation of docs/theory.md §3–§4 for an ArmSpec.

    q may be complex (complex-step differentiation goes through the kinematics).
    Quadrature: Gauss–Legendre with `points` nodes per link.
    """

    def __init__(self, spec: ArmSpec, points: int = 64):
        self.spec = spec
        self.n = len(spec.lengths)
        self.N = self.n + sum(spec.modes)
        xg, wg = np.polynomial.legendre.leggauss(points)
        self.x, self.wq, self.phi, self.phi2, self.tip_phi, self.tip_dphi, self.index = [], [], [], [], [], [], []
        self.H = []  # per link: H at the quadrature nodes and, last, at the tip: (P + 1, m, m)
        start = self.n
        for i in range(self.n):
            l = spec.lengths[i]
            x = 0.5 * l * (xg + 1.0)
            self.x.append(x)
            self.wq.append(0.5 * l * wg)
            m = spec.modes[i]
            self.index.append(np.arange(start, start + m))
            start += m
            if m:
                shape = spec.shapes[i]
                self.phi.append(np.asarray(shape(x, 0)).reshape(m, -1))
                self.phi2.append(np.asarray(shape(x, 2)).reshape(m, -1))
                self.tip_phi.append(np.asarray(shape(np.array([l]), 0)).reshape(m))
                self.tip_dphi.append(np.asarray(shape(np.array([l]), 1)).reshape(m))
                self.H.append(self._shortening(shape, m, np.append(x, l), xg, wg))
            else:
                self.phi.append(np.zeros((0, points)))
                self.phi2.append(np.zeros((0, points)))
                self.tip_phi.append(np.zeros(0))
                self.tip_dphi.append(np.zeros(0))
                self.H.append(np.zeros((points + 1, 0, 0)))
        self.g = np.asarray(spec.gravity, dtype=float)
        # The exact bending energy: its own rule, 4 panels of 40 Gauss points per link.
        self.curv = []
        xc, wc = np.polynomial.legendre.leggauss(40)
        for i in range(self.n):
            l, m = spec.lengths[i], spec.modes[i]
            xs = np.concatenate([l / 4 * (p + 0.5 * (xc + 1.0)) for p in range(4)])
            ws = np.concatenate([l / 8 * wc] * 4)
            if m:
                shape = spec.shapes[i]
                self.curv.append((xs, ws, np.asarray(shape(xs, 1)).reshape(m, -1), np.asarray(shape(xs, 2)).reshape(m, -1)))
            else:
                self.curv.append(None)

    @staticmethod
    def _shortening(shape, m, nodes, xg, wg):
        """H_jk(x) = ∫_0^x φ_j' φ_k' ds at every x in nodes, each by its own
        Gauss–Legendre rule on [0, x] (len(xg) points)."""
        out = np.zeros((len(nodes), m, m))
        for k, x in enumerate(nodes):
            s = 0.5 * x * (xg + 1.0)
            d1 = np.asarray(shape(s, 1)).reshape(m, -1)
            out[k] = 0.5 * x * np.einsum("jp,kp,p->jk", d1, d1, wg)
        return out

    # -- kinematics (docs/theory.md §3) ---------------------------------------------
    def kinematics(self, q):
        """q: (..., N), real or complex. Returns dict with
        alpha (..., n), r (..., n+1, 2) [joints then tip], points list of (..., P, 2),
        payload_angle (...), w_tip (..., n)."""
        q = np.asarray(q)
        batch = q.shape[:-1]
        dtype = np.result_type(q.dtype, float)
        alpha = np.zeros(batch + (self.n,), dtype=dtype)
        r = np.zeros(batch + (self.n + 1, 2), dtype=dtype)
        w_tip = np.zeros(batch + (self.n,), dtype=dtype)
        points = []
        a = np.zeros(batch, dtype=dtype)
        r_i = np.zeros(batch + (2,), dtype=dtype)
        for i in range(self.n):
            a = a + q[..., i]  # α_1 = θ_1, α_{i+1} = α_i + w_i'(l_i) + θ_{i+1}
            alpha[..., i] = a
            r[..., i, :] = r_i
            d = q[..., self.index[i]]
            w = d @ self.phi[i]  # (..., P)
            wl = d @ self.tip_phi[i]
            dwl = d @ self.tip_dphi[i]
            w_tip[..., i] = wl
            c, s = np.cos(a)[..., None], np.sin(a)[..., None]
            x = self.x[i]
            l = self.spec.lengths[i]
            lx = l
            if self.spec.geometric_stiffening and self.spec.modes[i]:
                # x − ½ δᵀH(x)δ at the nodes and at the tip (docs/theory.md §8)
                sh = 0.5 * np.einsum("...j,pjk,...k->...p", d, self.H[i], d)
                x = x - sh[..., :-1]
                lx = l - sh[..., -1]
            p = np.stack([c * x - s * w, s * x + c * w], axis=-1) + r_i[..., None, :]
            points.append(p)
            c0, s0 = np.cos(a), np.sin(a)
            r_i = r_i + np.stack([c0 * lx - s0 * wl, s0 * lx + c0 * wl], axis=-1)
            # the tip turns by w'(l), or by the tangent angle asin(w'(l)) at the exact level (§19)
            a = a + (np.arcsin(dwl) if self.spec.exact_geometry else dwl)
        r[..., self.n, :] = r_i
        return dict(alpha=alpha, r=r, points=points, payload_angle=a, w_tip=w_tip)

    def point_position(self, q, link: int, x):
        """p_link(x) for real q and array x (docs/theory.md §3)."""
        q = np.asarray(q, dtype=float)
        x = np.atleast_1d(np.asarray(x, dtype=float))
        kin = self.kinematics(q)
        a = kin["alpha"][link]
        m = self.spec.modes[link]
        w = q[self.index[link]] @ np.asarray(self.spec.shapes[link](x, 0)).reshape(m, -1) if m else 0.0 * x
        R = np.array([[np.cos(a), -np.sin(a)], [np.sin(a), np.cos(a)]])
        ax = x
        if self.spec.geometric_stiffening and m:
            xg, wg = np.polynomial.legendre.leggauss(64)
            d = q[self.index[link]]
            H = self._shortening(self.spec.shapes[link], m, x, xg, wg)
            ax = x - 0.5 * np.einsum("j,pjk,k->p", d, H, d)
        return kin["r"][link] + (R @ np.stack([ax, w])).T

    # -- mass matrix and kinetic energy (docs/theory.md §4) ----------------------------
    def _jacobians(self, q):
        """∂(everything)/∂q by complex step: a batch of N perturbed copies of q."""
        q = np.asarray(q, dtype=float)
        h = COMPLEX_STEP
        kin = self.kinematics(q[None, :] + 1j * h * np.eye(self.N))
        J = {key: (np.imag(v) / h if not isinstance(v, list) else [np.imag(p) / h for p in v]) for key, v in kin.items()}
        return J  # leading axis = coordinate k

    def mass_matrix(self, q):
        s = self.spec
        J = self._jacobians(q)
        M = np.zeros((self.N, self.N))
        for i in range(self.n):
            Jp = J["points"][i]  # (N, P, 2)
            M += s.rhos[i] * np.einsum("kpd,lpd,p->kl", Jp, Jp, self.wq[i])
            if i >= 1:
                Jr = J["r"][:, i, :]
                M += s.hub_masses[i] * Jr @ Jr.T
            Ja = J["alpha"][:, i]
            M += s.hub_inertias[i] * np.outer(Ja, Ja)
        Jt = J["r"][:, self.n, :]
        M += s.payload_mass * Jt @ Jt.T
        Jpa = J["payload_angle"]
        M += s.payload_inertia * np.outer(Jpa, Jpa)
        return M

    def kinetic_energy(self, q, qd):
        """T of docs/theory.md §4 from the velocities of every point (directional
        complex step ṗ = ∂p/∂q q̇), not from the mass matrix."""
        s = self.spec
        h = COMPLEX_STEP
        kin = self.kinematics(np.asarray(q, float) + 1j * h * np.asarray(qd, float))
        T = 0.0
        for i in range(self.n):
            v = np.imag(kin["points"][i]) / h
            T += 0.5 * s.rhos[i] * np.sum(self.wq[i] * np.sum(v * v, axis=-1))
            if i >= 1:
                vr = np.imag(kin["r"][i]) / h
                T += 0.5 * s.hub_masses[i] * vr @ vr
            T += 0.5 * s.hub_inertias[i] * (np.imag(kin["alpha"][i]) / h) ** 2
        vt = np.imag(kin["r"][self.n]) / h
        T += 0.5 * s.payload_mass * vt @ vt + 0.5 * s.payload_inertia * (np.imag(kin["payload_angle"]) / h) ** 2
        return T

    # -- potential energy and gravity ---------------------------------------------
    def gravity_energy(self, q):
        """U_g = −gᵀ[Σ∫ρ p dx + Σ_{i≥2} m_h,i r_i + m_p p_n(l_n)] (docs/theory.md §4), batched."""
        s = self.spec
        kin = self.kinematics(q)
        moment = 0.0
        for i in range(self.n):
            moment = moment + s.rhos[i] * np.einsum("...pd,p->...d", kin["points"][i], self.wq[i])
            if i >= 1:
                moment = moment + s.hub_masses[i] * kin["r"][..., i, :]
        moment = moment + s.payload_mass * kin["r"][..., self.n, :]
        return -(moment @ self.g)

    def elastic_energy(self, q):
        """½ Σ ∫ EI (w_i'')² dx by quadrature of the shapes' second derivatives;
        at the exact level ½ Σ ∫ EI w''²/(1 − w'²) dx (docs/theory.md §19). q may be
        complex (complex step)."""
        q = np.asarray(q)
        if not np.iscomplexobj(q):
            q = q.astype(float)
        U = 0.0
        for i in range(self.n):
            if not self.spec.modes[i]:
                continue
            d = q[..., self.index[i]]
            if self.spec.exact_geometry:
                xs, ws, p1, p2 = self.curv[i]
                w1, w2 = d @ p1, d @ p2
                if np.any(np.abs(np.real(w1)) >= 1.0):
                    raise ValueError("|w'| >= 1")
                U = U + 0.5 * self.spec.rigidities[i] * np.sum(ws * w2 * w2 / (1.0 - w1 * w1), axis=-1)
            else:
                w2 = d @ self.phi2[i]
                U = U + 0.5 * self.spec.rigidities[i] * np.sum(self.wq[i] * w2 * w2, axis=-1)
        return U

    def stiffness_force(self, q):
        """∂U_elastic/∂q by complex step of elastic_energy."""
        q = np.asarray(q, dtype=float)
        h = COMPLEX_STEP
        return np.imag(self.elastic_energy(q[None, :] + 1j * h * np.eye(self.N))) / h

    def tangent_stiffness(self, q, rel: float = 1e-3):
        """∂²U_elastic/∂q², columns by 4th-order central differences of stiffness_force."""
        q = np.asarray(q, dtype=float)
        eps = self.coordinate_steps(rel)
        return np.array([self._central(self.stiffness_force, q, b, eps[b]) for b in range(self.N)]).T

    def stiffness_matrix(self):
        """Hessian of the elastic energy: ∫EI φ_j'' φ_k'' dx per link block."""
        K = np.zeros((self.N, self.N))
        for i in range(self.n):
            idx = self.index[i]
            K[np.ix_(idx, idx)] = self.spec.rigidities[i] * np.einsum("jp,kp,p->jk", self.phi2[i], self.phi2[i], self.wq[i])
        return K

    def potential_energy(self, q):
        return float(self.elastic_energy(np.asarray(q, float))) + float(np.real(self.gravity_energy(np.asarray(q, float))))

    def gravity_forces(self, q):
        """G = ∂U_g/∂q by complex step."""
        q = np.asarray(q, dtype=float)
        h = COMPLEX_STEP
        return np.imag(self.gravity_energy(q[None, :] + 1j * h * np.eye(self.N))) / h

    # -- derivatives by 4th-order central differences -----------------------------
    def coordinate_steps(self, rel: float = 1e-3):
        """Finite-difference steps: rel rad for joints, a modal step that moves the
        link tip by rel·l for modes."""
        eps = np.full(self.N, rel)
        for i in range(self.n):
            if self.spec.modes[i]:
                eps[self.index[i]] = rel * self.spec.lengths[i] / np.abs(self.tip_phi[i]).clip(min=1e-300)
                if self.spec.exact_geometry:
                    # asin(w') and 1/(1 − w'²) vary on the scale of the slope: a modal
                    # step that changes the largest slope of the link by rel/10
                    eps[self.index[i]] = 0.1 * rel / np.abs(self.curv[i][2]).max(axis=1)
        return eps

    def _central(self, f, q, b, eps):
        e = np.zeros(self.N)
        e[b] = eps
        return (-f(q + 2 * e) + 8 * f(q + e) - 8 * f(q - e) + f(q - 2 * e)) / (12 * eps)

    def mass_matrix_derivatives(self, q, rel: float = 1e-3):
        """dM[b] = ∂M/∂q_b, shape (N, N, N), 4th-order central differences."""
        q = np.asarray(q, dtype=float)
        eps = self.coordinate_steps(rel)
        return np.array([self._central(self.mass_matrix, q, b, eps[b]) for b in range(self.N)])

    def christoffel(self, q, rel: float = 1e-3):
        """c[k, a, b] = ½(∂M_ka/∂q_b + ∂M_kb/∂q_a − ∂M_ab/∂q_k) (first kind)."""
        dM = self.mass_matrix_derivatives(q, rel)  # dM[b, k, a] = ∂M_ka/∂q_b
        dMka_b = np.transpose(dM, (1, 2, 0))  # [k, a, b]
        return 0.5 * (dMka_b + np.transpose(dMka_b, (0, 2, 1)) - dM)

    def coriolis_centrifugal(self, q, qd, rel: float = 1e-3):
        """h_k = Σ (∂M_ka/∂q_b − ½ ∂M_ab/∂q_k) q̇_a q̇_b (docs/theory.md §4)."""
        qd = np.asarray(qd, dtype=float)
        dM = self.mass_matrix_derivatives(q, rel)
        term1 = np.einsum("bka,a,b->k", dM, qd, qd)
        term2 = 0.5 * np.einsum("kab,a,b->k", dM, qd, qd)
        return term1 - term2

    def coriolis_matrix(self, q, qd, rel: float = 1e-3):
        """C with C q̇ = h, C_ka = Σ_b c[k, a, b] q̇_b (Christoffel form)."""
        return np.einsum("kab,b->ka", self.christoffel(q, rel), np.asarray(qd, float))

    def gravity_jacobian(self, q, rel: float = 1e-3):
        """∂G/∂q, columns by 4th-order central differences of the complex-step G."""
        q = np.asarray(q, dtype=float)
        eps = self.coordinate_steps(rel)
        return np.array([self._central(self.gravity_forces, q, b, eps[b]) for b in range(self.N)]).T


# ---------------------------------------------------------------------------
# 5. Textbook rigid two-link planar arm
# ---------------------------------------------------------------------------


def rigid_two_link(
    q,
    qd,
    m1: float,
    l1: float,
    m2: float,
    l2: float,
    hub0_inertia: float = 0.0,
    hub1_mass: float = 0.0,
    hub1_inertia: float = 0.0,
    payload_mass: float = 0.0,
    payload_inertia: float = 0.0,
    gravity=(0.0, 0.0),
):
    """M(q), h(q, q̇), G(q) of the rigid planar 2R arm of two uniform rods.

    Spong, Hutchinson & Vidyasagar, Robot Modeling and Control (2006), §7.4.1
    "Two-link revolute joint arm": link i of mass m_i, length l_i, centre of mass
    at l_ci = l_i/2, centroidal inertia I_i = m_i l_i²/12:
        d11 = m1 lc1² + m2 (l1² + lc2² + 2 l1 lc2 cos q2) + I1 + I2
        d12 = m2 (lc2² + l1 lc2 cos q2) + I2,   d22 = m2 lc2² + I2
        h = −m2 l1 lc2 sin q2:   c1 = 2h q̇1 q̇2 + h q̇2²,   c2 = −h q̇1²
    Gravity for a general in-plane g (Spong's g = (0, −g)): U = −gᵀ Σ m_k p_ck.
    Extras, each a textbook point body added to the same expressions:
      rotary inertia on link 1's angle q1 (hub 0): d11 += J
      point mass at joint 2 (hub 1), at l1 (cos q1, sin q1): d11 += m l1²
      rotary inertia on link 2's angle q1 + q2 (hub 1, payload): d11, d12, d22 += J
      point mass at the tip (payload), like link 2 with lc2 = l2 and I = 0.
    """
    q1, q2 = q
    qd1, qd2 = qd
    c2, s2 = math.cos(q2), math.sin(q2)
    lc1, lc2 = l1 / 2.0, l2 / 2.0
    I1, I2 = m1 * l1**2 / 12.0, m2 * l2**2 / 12.0
    # Spong's two rods
    d11 = m1 * lc1**2 + m2 * (l1**2 + lc2**2 + 2 * l1 * lc2 * c2) + I1 + I2
    d12 = m2 * (lc2**2 + l1 * lc2 * c2) + I2
    d22 = m2 * lc2**2 + I2
    hc = -m2 * l1 * lc2 * s2
    # payload point mass at distance l2 along link 2
    mp = payload_mass
    d11 += mp * (l1**2 + l2**2 + 2 * l1 * l2 * c2)
    d12 += mp * (l2**2 + l1 * l2 * c2)
    d22 += mp * l2**2
    hc += -mp * l1 * l2 * s2
    # hub 1 point mass at joint 2
    d11 += hub1_mass * l1**2
    # rotary inertias
    d11 += hub0_inertia
    Jb = hub1_inertia + payload_inertia
    d11 += Jb
    d12 += Jb
    d22 += Jb
    M = np.array([[d11, d12], [d12, d22]])
    h = np.array([2 * hc * qd1 * qd2 + hc * qd2**2, -hc * qd1**2])
    # gravity: U = −gᵀ[m1 pc1 + m2 pc2 + m_h1 r2 + m_p p_tip]
    gx, gy = gravity
    c1, s1 = math.cos(q1), math.sin(q1)
    c12, s12 = math.cos(q1 + q2), math.sin(q1 + q2)
    # ∂/∂q of gᵀ(cos a, sin a) is gᵀ(−sin a, cos a)
    d1 = -gx * s1 + gy * c1
    d12g = -gx * s12 + gy * c12
    first1 = m1 * lc1 + (m2 + hub1_mass + mp) * l1  # moment of everything about joint 1 along link 1
    first2 = m2 * lc2 + mp * l2
    G = -np.array([first1 * d1 + first2 * d12g, first2 * d12g])
    return M, h, G


# ---------------------------------------------------------------------------
# 6. Beam on a rotational root spring (an elastic joint, docs/theory.md §21)
# ---------------------------------------------------------------------------


def fe_spring_root_beam_frequencies(
    length: float,
    rho: float,
    EI: float,
    root_stiffness: float,
    root_inertia: float = 0.0,
    tip_mass: float = 0.0,
    tip_inertia: float = 0.0,
    motor_inertia: float | None = None,
    elements: int = 200,
    count: int = 6,
) -> np.ndarray:
    """Natural frequencies [rad/s] of a beam pinned at its root (w(0) = 0, the
    root slope free) whose root slope is restrained by a rotational spring
    `root_stiffness` k, with a rotary inertia `root_inertia` (the hub) on the
    root slope and a tip body (tip_mass, tip_inertia) on the last node.

    motor_inertia None: the spring's other end is fixed (the motor held).
    A number J: the spring's other end is a free rotary inertia J (the motor,
    link-side J_m r²); the one zero root (everything turning together) is
    dropped. Hermite cubics as in fe_beam_frequencies; the frequencies are the
    Rayleigh quotients of the eigenvectors, the strain energy summed element by
    element plus ½ k (motor − root slope)².
    """
    n_beam = 2 * (elements + 1)
    free_motor = motor_inertia is not None
    n_dof = n_beam + (1 if free_motor else 0)
    h = length / elements
    K, M = _assembled_beam(length, rho, EI, elements, n_dof)
    M[1, 1] += root_inertia
    M[n_beam - 2, n_beam - 2] += tip_mass
    M[n_beam - 1, n_beam - 1] += tip_inertia
    K[1, 1] += root_stiffness
    if free_motor:
        m = n_beam
        K[m, m] += root_stiffness
        K[1, m] -= root_stiffness
        K[m, 1] -= root_stiffness
        M[m, m] += motor_inertia
    keep = np.arange(1, n_dof)  # w(0) = 0
    skip = 1 if free_motor else 0
    w2, V = lowest_modes(K[np.ix_(keep, keep)], M[np.ix_(keep, keep)], skip + count)
    if skip:
        assert abs(w2[0]) < 1e-6 * w2[1], w2[:2]
    V = V[:, skip:]
    full = np.zeros((n_dof, V.shape[1]))
    full[keep] = V
    w, r = full[0:n_beam:2], full[1:n_beam:2]
    dw = w[1:] - w[:-1]
    ca = (6.0 * dw - h * (4.0 * r[:-1] + 2.0 * r[1:])) / h**2
    cb = (-6.0 * dw + h * (2.0 * r[:-1] + 4.0 * r[1:])) / h**2
    strain = EI * np.sum(h * (ca * ca + ca * cb + cb * cb) / 3.0, axis=0)
    twist = full[n_beam] - r[0] if free_motor else -r[0]
    strain = strain + root_stiffness * twist * twist
    kinetic = np.einsum("ik,ij,jk->k", full, M, full)
    return np.sqrt(strain / kinetic)


def fe_spring_root_beam_frequencies_extrapolated(*args, elements: int = 200, **kwargs) -> np.ndarray:
    """Richardson extrapolation (O(h⁴)) of fe_spring_root_beam_frequencies from
    `elements` and 2·`elements`."""
    w1 = fe_spring_root_beam_frequencies(*args, elements=elements, **kwargs) ** 2
    w2 = fe_spring_root_beam_frequencies(*args, elements=2 * elements, **kwargs) ** 2
    return np.sqrt((16.0 * w2 - w1) / 15.0)
