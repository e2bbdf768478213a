"""Property-based tests (Hypothesis) over random valid arms and random bad input.

Random arms have 1-5 links with 0-6 modes each and parameters spread over
several orders of magnitude. The properties are identities of Lagrangian
mechanics that do not depend on flexarm's own numbers:

* M(q) is symmetric positive definite;
* the instantaneous power balance d(T+U)/dt = θ̇ᵀτ − q̇ᵀDq̇, which holds
  exactly for q̈ from the forward dynamics when q̇ᵀh = ½ q̇ᵀṀq̇ (checked with
  Ṁ from a central difference of M along q̇);
* forward and inverse dynamics are inverses of each other;
* invalid input always raises ValueError, never crashes.

The test budgets below add up to more than 10,000 generated cases.
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import HealthCheck, assume, given, note, settings
from hypothesis import strategies as st

import flexarm

SETTINGS = dict(deadline=None, suppress_health_check=[HealthCheck.too_slow], derandomize=True)


def log_uniform(lo: float, hi: float):
    return st.floats(math.log10(lo), math.log10(hi)).map(lambda e: 10.0**e)


@st.composite
def arms(draw, max_links: int = 5, max_modes: int = 6, gravity: bool | None = None):
    n = draw(st.integers(1, max_links))
    links, hubs = [], []
    for _ in range(n):
        links.append(
            flexarm.Link(
                length=draw(log_uniform(0.05, 5.0)),
                mass_per_length=draw(log_uniform(0.01, 100.0)),
                flexural_rigidity=draw(log_uniform(0.1, 1e6)),
                modes=draw(st.integers(0, max_modes)),
                damping_ratio=draw(st.sampled_from([0.0, 0.01, 0.2])),
            )
        )
        hubs.append(
            flexarm.Hub(
                mass=draw(st.sampled_from([0.0, 0.5, 3.0])),
                inertia=draw(st.sampled_from([0.0, 1e-3, 0.1])),
                friction=draw(st.sampled_from([0.0, 0.05])),
            )
        )
    payload = flexarm.Payload(draw(st.sampled_from([0.0, 0.1, 2.0])), draw(st.sampled_from([0.0, 1e-3])))
    use_gravity = draw(st.booleans()) if gravity is None else gravity
    g = (0.0, -9.81) if use_gravity else (0.0, 0.0)
    # both models: the linear one and geometric stiffening (docs/theory.md §8)
    arm = flexarm.Arm(links, hubs, payload, gravity=g, geometric_stiffening=draw(st.booleans()))
    # Keep each link's tip body within the range the mode solver is specified
    # for (μ, η ≤ 1e3): beyond it the arm is physically degenerate (a gram-scale
    # link carrying hundreds of kilograms gives cond(M) ~ 1e16).
    for i, link in enumerate(links):
        tip_mass, tip_inertia = arm.default_tip_body(i)
        assume(tip_mass <= 1e3 * link.mass and tip_inertia <= 1e3 * link.mass * link.length**2)
    note(f"links={[(l.length, l.mass_per_length, l.flexural_rigidity, l.modes, l.damping_ratio) for l in links]} "
         f"hubs={[(h.mass, h.inertia, h.friction) for h in hubs]} payload={payload} gravity={g} "
         f"geometric_stiffening={arm.geometric_stiffening}")
    return arm


@st.composite
def arm_and_state(draw, **kw):
    arm = draw(arms(**kw))
    rng = np.random.default_rng(draw(st.integers(0, 2**32 - 1)))
    N, n = arm.dof, arm.n_links
    q = np.zeros(N)
    q[:n] = rng.uniform(-np.pi, np.pi, n)
    # Modal amplitudes giving tip deflections up to ~10 % of each link and tip
    # slopes up to ~0.1 rad (a mode pinned by a heavy tip body has a tiny tip
    # value; its amplitude is then bounded by its slope).
    for i in range(n):
        m = arm.mode_count(i)
        if m:
            modes = arm.modes(i)
            k = arm.mode_index(i)
            bound = np.minimum(arm.links[i].length / np.maximum(np.abs(modes.tip_value), 1e-9),
                               1.0 / np.maximum(np.abs(modes.tip_slope), 1e-9))
            q[k : k + m] = rng.normal(size=m) * 0.1 * bound / m
    qd = rng.normal(size=N) * 0.5
    tau = rng.normal(size=n)
    return arm, q, qd, tau


@settings(max_examples=2000, **SETTINGS)
@given(arm_and_state())
def test_mass_matrix_is_symmetric_positive_definite(case):
    arm, q, _, _ = case
    M = arm.mass_matrix(q)
    assert np.all(np.isfinite(M))
    assert np.allclose(M, M.T, rtol=0, atol=1e-14 * np.abs(M).max())
    np.linalg.cholesky(M)  # raises LinAlgError unless positive definite


@settings(max_examples=2000, **SETTINGS)
@given(arm_and_state())
def test_forward_then_inverse_dynamics_round_trip(case):
    arm, q, qd, tau = case
    qdd = arm.forward_dynamics(q, qd, tau)
    force = arm.inverse_dynamics(q, qd, qdd)
    expected = np.zeros(arm.dof)
    expected[: arm.n_links] = tau
    M = arm.mass_matrix(q)
    # Residual relative to the size of the terms M q̈ (conditioning of M).
    scale = np.abs(M) @ np.abs(qdd) + np.abs(tau).max() + 1e-300
    assert np.all(np.abs(force - expected) <= 1e-9 * scale.max())


@settings(max_examples=2500, **SETTINGS)
@given(arm_and_state(max_links=4, max_modes=4))
def test_instantaneous_power_balance(case):
    arm, q, qd, tau = case
    # q̇ᵀh = ½ q̇ᵀ Ṁ q̇ (Ṁ along q̇ by a central difference) is what makes
    # d(T+U)/dt = θ̇ᵀτ − q̇ᵀDq̇ for the forward dynamics.
    h = arm.coriolis_centrifugal(q, qd)
    # Fourth-order central difference along q̇. M depends on q through sines
    # and cosines of the frame angles α (linear in q, including the tip slopes
    # of the links) and polynomially on δ; a step that turns every frame by at
    # most 2e-3 rad keeps the truncation near 1e-13 relative, while the
    # round-off of M (~1e-16 of its entries) is amplified only by 1/e.
    angle_rate = float(np.abs(arm.link_angles(qd)).max())
    e = 2e-3 / max(1.0, angle_rate, float(np.abs(qd).max()))
    Mdot = (
        -arm.mass_matrix(q + 2 * e * qd)
        + 8 * arm.mass_matrix(q + e * qd)
        - 8 * arm.mass_matrix(q - e * qd)
        + arm.mass_matrix(q - 2 * e * qd)
    ) / (12 * e)
    lhs = qd @ h
    rhs = 0.5 * qd @ Mdot @ qd
    size_M = np.abs(qd) @ np.abs(arm.mass_matrix(q)) @ np.abs(qd)
    # Tolerance: the difference scheme's truncation (relative to the terms of
    # Ṁ) plus its round-off (about 1e-16/e ≈ 1e-13 relative to M; 1e-10 allowed).
    tol = 1e-6 * (np.abs(qd) @ np.abs(Mdot) @ np.abs(qd)) + 1e-10 * size_M
    assert abs(lhs - rhs) <= tol
    # The power balance itself, with the energy rates from their definitions.
    qdd = arm.forward_dynamics(q, qd, tau)
    M = arm.mass_matrix(q)
    G = arm.gravity_forces(q)
    K = arm.stiffness_matrix()
    D = arm.damping_matrix()
    dT = qd @ M @ qdd + 0.5 * qd @ Mdot @ qd
    dU = qd @ (K @ q + G)
    power = qd[: arm.n_links] @ tau - qd @ D @ qd
    terms = abs(qd @ M @ qdd) + abs(0.5 * qd @ Mdot @ qd) + abs(qd @ K @ q) + abs(qd @ G) + abs(power)
    # q̈ comes from a backward-stable Cholesky solve: its residual M q̈ − (Bτ − h − Kq − Dq̇ − G) is
    # bounded by a few N·eps·|M||q̈|, and the balance inherits q̇ᵀ(residual). That bound, not the size
    # of the terms, limits the balance when M is ill-conditioned (a very light link beside a stiff one).
    solve_roundoff = 1e-13 * (np.abs(qd) @ np.abs(M) @ np.abs(qdd))
    assert abs(dT + dU - power) <= 1e-6 * terms + 1e-10 * size_M + solve_roundoff


@settings(max_examples=1000, **SETTINGS)
@given(arm_and_state(max_links=3, max_modes=3))
def test_energy_matches_its_definition(case):
    arm, q, qd, _ = case
    T, U = arm.energy(q, qd)
    M = arm.mass_matrix(q)
    assert T == pytest.approx(0.5 * qd @ M @ qd, rel=1e-12, abs=1e-300)
    assert T >= 0.0
    # ∂U/∂q = K q + G by central differences of the reported potential.
    grad = np.empty(arm.dof)
    for k in range(arm.dof):
        step = np.zeros(arm.dof)
        e = 1e-6 * (1.0 + abs(q[k]))
        step[k] = e
        grad[k] = (arm.energy(q + step, qd)[1] - arm.energy(q - step, qd)[1]) / (2 * e)
    expected = arm.stiffness_matrix() @ q + arm.gravity_forces(q)
    scale = np.abs(arm.stiffness_matrix() @ q).max() + np.abs(arm.gravity_forces(q)).max() + abs(U) + 1e-12
    assert np.allclose(grad, expected, rtol=0, atol=1e-5 * scale)


# ---------------------------------------------------------------------------
# Invalid input: always the documented ValueError, never a crash.
# ---------------------------------------------------------------------------

bad_numbers = st.sampled_from([0.0, -1.0, -1e-300, math.nan, math.inf, -math.inf])


@settings(max_examples=500, **SETTINGS)
@given(field=st.sampled_from(["length", "mass_per_length", "flexural_rigidity"]), value=bad_numbers)
def test_bad_link_parameters_raise_value_error_naming_the_field(field, value):
    kwargs = dict(length=1.0, mass_per_length=1.0, flexural_rigidity=1.0)
    kwargs[field] = value
    with pytest.raises(ValueError, match=field):
        flexarm.Link(**kwargs)


@settings(max_examples=300, **SETTINGS)
@given(modes=st.one_of(st.integers(-1000, -1), st.integers(61, 10_000)))
def test_bad_mode_counts_raise(modes):
    with pytest.raises(ValueError, match="modes"):
        flexarm.Link(1.0, 1.0, 1.0, modes=modes)


@settings(max_examples=500, **SETTINGS)
@given(field=st.sampled_from(["mass", "inertia", "friction"]),
       value=st.sampled_from([-1.0, -1e-12, math.nan, math.inf]))
def test_bad_hub_parameters_raise(field, value):
    with pytest.raises(ValueError, match=field):
        flexarm.Hub(**{field: value})


@settings(max_examples=1500, **SETTINGS)
@given(case=arm_and_state(max_links=3, max_modes=3),
       which=st.sampled_from(["q", "qd", "tau"]),
       kind=st.sampled_from(["short", "long", "nan", "inf", "2d", "text"]))
def test_bad_state_vectors_raise_value_error_naming_the_argument(case, which, kind):
    arm, q, qd, tau = case
    args = {"q": q, "qd": qd, "tau": tau}
    good = args[which]
    if kind == "short":
        bad = good[:-1]
    elif kind == "long":
        bad = np.r_[good, 0.0]
    elif kind == "nan":
        bad = good.copy()
        bad[-1] = np.nan
    elif kind == "inf":
        bad = good.copy()
        bad[0] = np.inf
    elif kind == "2d":
        bad = np.vstack([good, good])
    else:
        bad = "not a vector"
    args[which] = bad
    with pytest.raises(ValueError, match=which):
        arm.forward_dynamics(args["q"], args["qd"], args["tau"])


@settings(max_examples=300, **SETTINGS)
@given(mu=st.one_of(st.floats(max_value=-1e-300, allow_nan=False, allow_infinity=True), st.just(math.nan)),
       count=st.integers(1, 40))
def test_bad_frequency_root_ratios_raise(mu, count):
    with pytest.raises(ValueError, match="mass_ratio"):
        flexarm.frequency_roots(count, mass_ratio=mu)
    with pytest.raises(ValueError, match="inertia_ratio"):
        flexarm.frequency_roots(count, inertia_ratio=mu)


def test_hub_count_must_match_link_count():
    link = flexarm.Link(1.0, 1.0, 1.0)
    with pytest.raises(ValueError, match="hubs"):
        flexarm.Arm([link, link], [flexarm.Hub()])
    with pytest.raises(ValueError, match="links"):
        flexarm.Arm([], [])
