"""Mode solver (docs/theory.md §5) against independent truth: published roots, the
boundary-value problem itself (evaluated here from the shapes), a Hermite
finite-element eigen-solve (reference.py) and a dense sign-change scan of the
frequency equation written out in reference.py."""

from __future__ import annotations

import math

import numpy as np
import pytest

import flexarm
import reference as ref

# Clamped-free (μ = η = 0) roots to 20 digits: the roots of 1 + cos λ cosh λ = 0,
# as tabulated e.g. by Blevins, Formulas for Natural Frequency and Mode Shape,
# table 8-1 (1.87510407, 4.69409113, 7.85475744, 10.99554073, 14.13716839);
# further digits recomputed with mpmath (30 significant digits) when writing
# this test.
CLAMPED_FREE = [
    1.8751040687119611664,
    4.6940911329741745764,
    7.8547574382376125649,
    10.995540734875466991,
    14.137168391046470581,
]

# μ = M_L/(ρl) = 1, η = 0: λ² as printed (Blevins table 8-1 case 4 / Laura,
# Pombo & Susemihl, J. Sound Vib. 37 (1974) 161), with their printed digits.
TIP_MASS_LAMBDA2 = [(1.557298, 1e-6), (16.25009, 1e-5), (50.89584, 1e-5), (105.1983, 1e-4), (179.2320, 1e-4)]


def test_clamped_free_roots_match_published_values_to_1e_10():
    r = flexarm.frequency_roots(5)
    for k, expected in enumerate(CLAMPED_FREE):
        assert abs(r[k] - expected) < 1e-10 * expected, (k, r[k], expected)
    # and the 8-digit textbook values to their printed digits
    for k, printed in enumerate([1.87510407, 4.69409113, 7.85475744, 10.99554073]):
        assert abs(r[k] - printed) <= 0.5e-8, (k, r[k], printed)


def test_clamped_free_high_roots_follow_the_asymptotic_formula():
    # cos λ = −sech λ: λ_k = (k − ½)π + O(2 e^{−λ}); beyond k ≈ 10 equal in double.
    r = flexarm.frequency_roots(30)
    independent = ref.clamped_free_roots(30)
    np.testing.assert_allclose(r, independent, rtol=4e-15, atol=0)
    for k in range(1, 31):
        asymptote = (k - 0.5) * math.pi
        assert abs(r[k - 1] - asymptote) <= 2.2 * math.exp(-asymptote) + 8 * np.finfo(float).eps * asymptote, k


def test_published_tip_mass_roots_to_their_printed_digits():
    r = flexarm.frequency_roots(5, mass_ratio=1.0, inertia_ratio=0.0)
    for k, (printed, unit) in enumerate(TIP_MASS_LAMBDA2):
        assert abs(r[k] ** 2 - printed) <= 0.5 * unit * (1 + 1e-9), (k, r[k] ** 2, printed)


def test_large_tip_mass_is_the_spring_mass_limit():
    # heavy point mass on a light cantilever: ω² → 3EI/(M_L l³) (1 + O(1/μ)), i.e. λ⁴ μ/3 → 1
    # (Rayleigh: the beam adds 33/140 of its mass; λ⁴ = 3/(μ + 33/140)).
    for mu in (1e2, 1e3, 1e4):
        lam = flexarm.frequency_roots(1, mu, 0.0)[0]
        assert lam**4 * (mu + 33.0 / 140.0) / 3.0 == pytest.approx(1.0, abs=2.0 / mu**2 + 1e-12)


def test_frequency_equation_matches_the_formula_of_theory():
    rng = np.random.default_rng(7)
    for mu, eta in [(0.0, 0.0), (1.0, 0.0), (0.0, 0.3), (2.5, 0.7), (1e3, 1e3)]:
        for lam in rng.uniform(0.01, 60.0, size=40):
            got = flexarm.frequency_equation(lam, mu, eta)
            scale = 1.0 + mu * lam + eta * lam**3 + mu * eta * lam**4
            expected = ref.frequency_equation_scaled(lam, mu, eta) * scale
            # backward error: relative to the size of the terms that cancel
            assert abs(got - expected) <= 1e-13 * 2 * scale, (lam, mu, eta, got, expected)


GRID = [0.0, 1e-3, 0.1, 1.0, 10.0, 1e3]


@pytest.mark.parametrize("mu", GRID)
def test_roots_are_increasing_sign_changes_and_none_is_missed(mu):
    for eta in GRID:
        r = flexarm.frequency_roots(31, mu, eta)
        assert np.all(np.diff(r) > 0), (mu, eta)
        assert r[0] > 0
        for lam in r[:30]:
            d = 1e-8 * lam
            lo = flexarm.frequency_equation(lam - d, mu, eta)
            hi = flexarm.frequency_equation(lam + d, mu, eta)
            assert lo * hi < 0, (mu, eta, lam, lo, hi)
        # an independent dense scan of the scaled equation below the midpoint of
        # roots 30 and 31 finds exactly 30 sign changes, one around each root
        brackets = ref.sign_change_brackets(0.5 * (r[29] + r[30]), mu, eta, step=1e-3)
        assert len(brackets) == 30, (mu, eta, len(brackets))
        for k, (a, b) in enumerate(brackets):
            assert a <= r[k] <= b, (mu, eta, k, a, r[k], b)
            assert flexarm.count_roots_below(b, mu, eta) - flexarm.count_roots_below(a, mu, eta) == 1


def test_roots_agree_with_an_independent_root_finder():
    for mu, eta in [(0.2, 0.0), (0.0, 0.05), (0.7, 0.03), (5.0, 2.0)]:
        np.testing.assert_allclose(
            flexarm.frequency_roots(12, mu, eta), ref.frequency_roots_scan(12, mu, eta), rtol=1e-13
        )


# ---------------------------------------------------------------------------
# Mode shapes: the boundary-value problem, evaluated from .shape()
# ---------------------------------------------------------------------------

TIP_BODIES = [(0.0, 0.0), (1.61, 0.0), (0.0, 0.05), (0.8, 0.02), (40.0, 3.0)]


def _link30():
    return flexarm.Link(0.7, 2.3, 5.0, modes=30)


def _sup_norm(modes, l):
    x = np.linspace(0.0, l, 4001)
    return np.max(np.abs(modes.shape(x, 0)), axis=1)


@pytest.mark.parametrize("tip", TIP_BODIES)
def test_30_modes_satisfy_both_tip_conditions_to_round_off(tip):
    ml, jl = tip
    link = _link30()
    modes = flexarm.link_modes(link, ml, jl)
    l, EI = link.length, link.flexural_rigidity
    beta, omega = modes.beta, modes.omega
    at_l = np.array([l])
    p0, p1, p2, p3 = (modes.shape(at_l, d)[:, 0] for d in range(4))
    size = _sup_norm(modes, l)  # natural scale of φ; φ^(d) ~ β^d · size
    # Backward error: each term at its natural scale (φ^(d) ~ β^d·size). With a
    # tip inertia, φ'(l) of a high mode is small (≈ 3e-3 of β·size at mode 30) and
    # only known to round-off of β·size, so it is not used as its own scale.
    # EI φ''(l) = ω² J_L φ'(l)
    r1 = EI * p2 - omega**2 * jl * p1
    assert np.all(np.abs(r1) <= 1e-13 * (EI * beta**2 + omega**2 * jl * beta) * size), r1
    # EI φ'''(l) = −ω² M_L φ(l)
    r2 = EI * p3 + omega**2 * ml * p0
    assert np.all(np.abs(r2) <= 1e-13 * (EI * beta**3 + omega**2 * ml) * size), r2
    # the library's own backward-error measure agrees
    for j in range(30):
        assert np.all(modes.tip_condition_residual(j) < 1e-12)
    # clamped end
    zero = np.array([0.0])
    assert np.all(np.abs(modes.shape(zero, 0)[:, 0]) <= 1e-13 * size)
    assert np.all(np.abs(modes.shape(zero, 1)[:, 0]) <= 1e-13 * beta * size)
    # sign convention φ(l) > 0, and tip_value / tip_slope are φ(l), φ'(l)
    assert np.all(p0 > 0)
    np.testing.assert_allclose(modes.tip_value, p0, rtol=1e-13, atol=1e-14 * size.max())
    np.testing.assert_allclose(modes.tip_slope, p1, rtol=1e-13, atol=1e-14 * (beta * size).max())


@pytest.mark.parametrize("tip", TIP_BODIES)
def test_30_modes_are_orthonormal_and_solve_the_beam_equation(tip):
    ml, jl = tip
    link = _link30()
    modes = flexarm.link_modes(link, ml, jl)
    l, rho, EI = link.length, link.mass_per_length, link.flexural_rigidity
    # composite Gauss–Legendre, 8 panels × 48 points: exact to round-off for these
    # shapes (λ_30 ≈ 93: products oscillate at up to 2β, ≈ 30 radians a panel)
    xg, wg = np.polynomial.legendre.leggauss(48)
    edges = np.linspace(0.0, l, 9)
    x = np.concatenate([0.5 * (b - a) * (xg + 1) + a for a, b in zip(edges[:-1], edges[1:])])
    w = np.concatenate([0.5 * (b - a) * wg for a, b in zip(edges[:-1], edges[1:])])
    phi = modes.shape(x, 0)
    phi2 = modes.shape(x, 2)
    at_l = np.array([l])
    tv, ts = modes.shape(at_l, 0)[:, 0], modes.shape(at_l, 1)[:, 0]
    mass = rho * (phi * w) @ phi.T + ml * np.outer(tv, tv) + jl * np.outer(ts, ts)
    # Round-off scale of entry (j, k): a shape evaluated at βx carries the rounding
    # of its argument, eps·λ·β^d·size, so each term of the inner product is known to
    # eps·λ_max·size_j·size_k·(ρl + M_L + J_L β_j β_k). Measured: at most 5× this.
    size = _sup_norm(modes, l)
    beta, lam = modes.beta, modes.lam
    scale = (
        np.finfo(float).eps
        * (1.0 + np.maximum.outer(lam, lam))
        * np.outer(size, size)
        * (rho * l + ml + jl * np.outer(beta, beta))
    )
    assert np.all(np.abs(mass - np.eye(30)) <= 20.0 * scale), np.max(np.abs(mass - np.eye(30)) / scale)
    assert np.max(np.abs(mass - np.eye(30))) < 2e-12
    # ∫EI φ_j'' φ_k'' = ω_j² δ_jk, relative to ω_j ω_k (measured 9e-15)
    stiff = EI * (phi2 * w) @ phi2.T
    w2 = modes.omega**2
    assert np.max(np.abs(stiff - np.diag(w2)) / np.sqrt(np.outer(w2, w2))) < 1e-13
    # EI φ'''' = ρω² φ in integral form: EI(φ'''(l) − φ'''(0)) = ρω² ∫φ dx, and the
    # derivatives are consistent: ∫φ^(d+1) = φ^(d)(l) − φ^(d)(0).
    zero = np.array([0.0])
    d3 = modes.shape(at_l, 3)[:, 0] - modes.shape(zero, 3)[:, 0]
    assert np.all(np.abs(EI * d3 - rho * w2 * (phi @ w)) <= 1e-12 * EI * beta**3 * size)
    for d in range(3):
        integral = modes.shape(x, d + 1) @ w
        jump = modes.shape(at_l, d)[:, 0] - modes.shape(zero, d)[:, 0]
        assert np.all(np.abs(integral - jump) <= 1e-12 * beta**d * size), d
    # omega and lam are consistent: ω = λ² √(EI/(ρ l⁴)), β = λ/l
    np.testing.assert_allclose(modes.omega, modes.lam**2 * math.sqrt(EI / (rho * l**4)), rtol=1e-14)
    np.testing.assert_allclose(modes.beta, modes.lam / l, rtol=1e-14)
    np.testing.assert_allclose(modes.frequency_hz, modes.omega / (2 * math.pi), rtol=1e-14)


@pytest.mark.parametrize("tip", [(0.0, 0.0), (1.61, 0.0), (0.0, 0.05), (0.8, 0.02), (40.0, 3.0)])
def test_frequencies_match_a_finite_element_eigen_solve(tip):
    ml, jl = tip
    link = flexarm.Link(0.7, 2.3, 5.0, modes=5)
    modes = flexarm.link_modes(link, ml, jl)
    fe = ref.fe_beam_frequencies_extrapolated(0.7, 2.3, 5.0, ml, jl, elements=100, count=5)
    # FE (100/200 elements, Richardson) is accurate to ~1e-11 for these modes
    np.testing.assert_allclose(modes.omega, fe, rtol=1e-9)


def test_tip_body_is_what_the_modes_report():
    link = flexarm.Link(1.2, 3.0, 7.0, modes=3)
    modes = flexarm.link_modes(link, 0.4, 0.06)
    assert modes.tip_mass == 0.4 and modes.tip_inertia == 0.06 and modes.length == 1.2
    np.testing.assert_allclose(
        modes.lam, flexarm.frequency_roots(3, 0.4 / (3.0 * 1.2), 0.06 / (3.0 * 1.2**3)), rtol=1e-15
    )


def test_rigid_link_has_no_modes():
    modes = flexarm.link_modes(flexarm.Link(1.0, 1.0, 1.0, modes=0), 1.0, 1.0)
    assert modes.count == 0
    assert modes.shape(np.array([0.5]), 0).shape == (0, 1)


# ---------------------------------------------------------------------------
# Link parameters
# ---------------------------------------------------------------------------


def test_rectangular_link_formulas():
    l, w, d, E, density = 0.9, 0.03, 0.002, 2.1e11, 7850.0
    link = flexarm.Link.rectangular(l, w, d, E, density, modes=3)
    assert link.mass_per_length == pytest.approx(density * w * d, rel=1e-15)
    assert link.flexural_rigidity == pytest.approx(E * w * d**3 / 12.0, rel=1e-15)
    assert link.length == l and link.modes == 3
    assert link.mass == pytest.approx(density * w * d * l, rel=1e-15)
    # steel strip 30 × 2 mm: EI = 2.1e11 · 0.03 · 8e-9 / 12 = 4.2 N m²; ρ = 0.471 kg/m
    assert link.flexural_rigidity == pytest.approx(4.2, rel=1e-12)
    assert link.mass_per_length == pytest.approx(0.471, rel=1e-12)


def test_link_attributes():
    link = flexarm.Link(0.5, 1.5, 2.5, modes=4, damping_ratio=[0.01, 0.02, 0.03, 0.04], tip_mass=0.2)
    assert (link.length, link.mass_per_length, link.flexural_rigidity, link.modes) == (0.5, 1.5, 2.5, 4)
    assert list(link.damping_ratio) == [0.01, 0.02, 0.03, 0.04]
    assert link.tip_mass == 0.2 and link.tip_inertia is None


NAN = float("nan")


@pytest.mark.parametrize(
    "kwargs, name",
    [
        (dict(length=0.0), "length"),
        (dict(length=-1.0), "length"),
        (dict(length=NAN), "length"),
        (dict(length=math.inf), "length"),
        (dict(mass_per_length=0.0), "mass_per_length"),
        (dict(mass_per_length=-2.0), "mass_per_length"),
        (dict(mass_per_length=NAN), "mass_per_length"),
        (dict(flexural_rigidity=0.0), "flexural_rigidity"),
        (dict(flexural_rigidity=-1.0), "flexural_rigidity"),
        (dict(flexural_rigidity=NAN), "flexural_rigidity"),
        (dict(modes=-1), "modes"),
        (dict(damping_ratio=-0.1), "damping_ratio"),
        (dict(damping_ratio=NAN), "damping_ratio"),
        (dict(modes=2, damping_ratio=[0.1, 0.1, 0.1]), "damping_ratio"),
        (dict(tip_mass=-1.0), "tip_mass"),
        (dict(tip_inertia=-1.0), "tip_inertia"),
        (dict(tip_mass=NAN), "tip_mass"),
    ],
)
def test_bad_link_parameters_raise_value_error_naming_the_parameter(kwargs, name):
    args = dict(length=1.0, mass_per_length=1.0, flexural_rigidity=1.0, modes=2)
    args.update(kwargs)
    with pytest.raises(ValueError, match=name):
        flexarm.Link(**args)


@pytest.mark.parametrize(
    "args, name",
    [
        ((0.0, 0.01, 0.01, 2e11, 7800.0), "length"),
        ((1.0, 0.0, 0.01, 2e11, 7800.0), "width"),
        ((1.0, 0.01, -0.01, 2e11, 7800.0), "depth"),
        ((1.0, 0.01, 0.01, NAN, 7800.0), "youngs_modulus"),
        ((1.0, 0.01, 0.01, 2e11, 0.0), "density"),
    ],
)
def test_bad_rectangular_parameters_raise_value_error(args, name):
    with pytest.raises(ValueError, match=name):
        flexarm.Link.rectangular(*args)


@pytest.mark.parametrize(
    "call, name",
    [
        (lambda: flexarm.frequency_roots(-1), "count"),
        (lambda: flexarm.frequency_roots(3, -1.0, 0.0), "mass_ratio"),
        (lambda: flexarm.frequency_roots(3, NAN, 0.0), "mass_ratio"),
        (lambda: flexarm.frequency_roots(3, 0.0, -0.5), "inertia_ratio"),
        (lambda: flexarm.frequency_roots(3, 0.0, NAN), "inertia_ratio"),
        (lambda: flexarm.frequency_roots(3, math.inf, 0.0), "mass_ratio"),
        (lambda: flexarm.frequency_equation(1.0, -1.0, 0.0), "mass_ratio"),
        (lambda: flexarm.link_modes(flexarm.Link(1.0, 1.0, 1.0), -1.0, 0.0), "tip_mass"),
        (lambda: flexarm.link_modes(flexarm.Link(1.0, 1.0, 1.0), 0.0, NAN), "tip_inertia"),
        (lambda: flexarm.link_modes(flexarm.Link(1.0, 1.0, 1.0)).shape(np.array([NAN])), "x"),
        (lambda: flexarm.link_modes(flexarm.Link(1.0, 1.0, 1.0)).shape(np.array([0.5]), 4), "derivative"),
        (lambda: flexarm.link_modes(flexarm.Link(1.0, 1.0, 1.0)).tip_condition_residual(2), "mode"),
    ],
)
def test_bad_solver_input_raises_value_error_naming_the_parameter(call, name):
    with pytest.raises(ValueError, match=name):
        call()
