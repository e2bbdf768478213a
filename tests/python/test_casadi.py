"""flexarm.casadi: the arm as CasADi functions (docs/casadi.md).

The CasADi graphs are replayed from the tape the C++ core records from its
templated equations; they are checked against the library's own public
functions (arm.forward_dynamics etc., whose production path for the linear
model and for M is separate double code), CasADi's Jacobians against the
library's dual-number derivatives, the parameter Jacobians against closed
forms (the parameters at the edge of the pass enter linearly) and against
central differences of rebuilt arms, and the compiled C against the VM.
"""

from __future__ import annotations

import subprocess
import sys
import sysconfig
from pathlib import Path

import numpy as np
import pytest

import flexarm

ca = pytest.importorskip("casadi")
fc = pytest.importorskip("flexarm.casadi")

ROOT = Path(__file__).resolve().parents[2]

# (modes per link): 1–4 links, 0–6 modes, rigid links among flexible ones.
CASES = [(0,), (3,), (2, 2), (6, 0), (0, 3, 1), (1, 0, 2, 1)]


def make_arm(modes, stiffening, gravity=(0.0, -9.81), payload=(0.2, 2e-3)):
    n = len(modes)
    links = [
        flexarm.Link(length=0.5 + 0.15 * i, mass_per_length=0.8 + 0.3 * i, flexural_rigidity=4.0 + 3.0 * i,
                     modes=m, damping_ratio=0.02 + 0.01 * i)
        for i, m in enumerate(modes)
    ]
    hubs = [flexarm.Hub(mass=0.0 if i == 0 else 0.4, inertia=0.01 + 0.005 * i, friction=0.05 + 0.02 * i)
            for i in range(n)]
    return flexarm.Arm(links, hubs, flexarm.Payload(*payload), gravity=gravity, geometric_stiffening=stiffening)


def random_state(arm, rng):
    """A state with large deflections (about 10 % of each link's length)."""
    N, n = arm.dof, arm.n_links
    q, qd = rng.uniform(-1.5, 1.5, N), rng.uniform(-2.0, 2.0, N)
    for i, link in enumerate(arm.links):
        k = arm.mode_index(i)
        scale = 0.1 * link.length * np.sqrt(link.mass_per_length * link.length)
        q[k : k + link.modes] *= scale / np.arange(1, link.modes + 1) ** 2
        qd[k : k + link.modes] *= 10 * scale
    return q, qd, rng.uniform(-1.0, 1.0, n)


def num(v):
    return np.asarray(ca.DM(v)).astype(float)


def close(a, b, tol, scale=None):
    a, b = np.asarray(a, float), np.asarray(b, float)
    s = np.max(np.abs(b)) if scale is None else scale
    return np.max(np.abs(a - b)) <= tol * max(s, 1e-300)


ARMS = [pytest.param(m, s, id=f"{'-'.join(map(str, m))}-{'stiff' if s else 'linear'}")
        for m in CASES for s in (True, False)]


@pytest.fixture(scope="module")
def functions():
    """The CasADi functions of each case, built once."""
    cache = {}

    def get(modes, stiffening):
        key = (modes, stiffening)
        if key not in cache:
            arm = make_arm(modes, stiffening)
            cache[key] = (arm, fc.dynamics(arm), fc.inverse_dynamics(arm), fc.mass_matrix(arm),
                          fc.kinematics(arm), fc.energy(arm), fc.implicit_dynamics(arm))
        return cache[key]

    return get


@pytest.mark.parametrize("modes, stiffening", ARMS)
def test_functions_equal_the_library(functions, modes, stiffening):
    arm, f, fid, fM, fk, fe, fimp = functions(modes, stiffening)
    N, n = arm.dof, arm.n_links
    rng = np.random.default_rng(len(modes) * 10 + sum(modes) + stiffening)
    for _ in range(3):
        q, qd, tau = random_state(arm, rng)
        qdd_ref = arm.forward_dynamics(q, qd, tau)
        xdot = num(f(np.r_[q, qd], tau)).ravel()
        assert np.array_equal(xdot[:N], qd)
        qdd = xdot[N:]
        if not close(qdd, qdd_ref, 1e-12):
            # Ill-conditioned M: the residual of the equations, to the size of their terms.
            M = arm.mass_matrix(q)
            residual = arm.inverse_dynamics(q, qd, qdd) - np.r_[tau, np.zeros(N - n)]
            terms = np.max(np.abs(M)) * np.max(np.abs(qdd)) + np.max(np.abs(arm.inverse_dynamics(q, qd, 0 * q)))
            assert np.max(np.abs(residual)) <= 1e-12 * terms, np.linalg.cond(M)
        qdd2 = rng.uniform(-3, 3, N)
        assert close(num(fid(q, qd, qdd2)).ravel(), arm.inverse_dynamics(q, qd, qdd2), 1e-12)
        M = num(fM(q))
        assert np.array_equal(M, M.T)
        assert close(M, arm.mass_matrix(q), 1e-12)
        ee, tip = fk(q)
        assert close(num(ee).ravel(), arm.end_effector(q), 1e-12)
        assert close(num(tip).ravel(), [arm.tip_deflection(q, i) for i in range(n)], 1e-12, scale=1.0)
        kinetic, potential = (float(v) for v in fe(q, qd))
        e_ref = arm.energy(q, qd)
        assert abs(kinetic - e_ref[0]) <= 1e-12 * abs(e_ref[0])
        assert abs(potential - e_ref[1]) <= 1e-12 * (abs(e_ref[1]) + kinetic)
        # The implicit residual vanishes at ẋ = f(x, u) (to the size of its terms).
        r = num(fimp(np.r_[q, qd], np.r_[qd, qdd_ref], tau)).ravel()
        assert np.max(np.abs(r[:N])) == 0.0
        assert np.max(np.abs(r[N:])) <= 1e-11 * (np.max(np.abs(M)) * np.max(np.abs(qdd_ref)) + 1.0)


@pytest.mark.parametrize("stiffening", [True, False])
def test_point_positions(stiffening):
    arm = make_arm((2, 0, 3), stiffening)
    q, _, _ = random_state(arm, np.random.default_rng(3))
    for link in range(arm.n_links):
        for x in (0.0, 0.37 * arm.links[link].length, arm.links[link].length):
            p = num(fc.point(arm, link, x)(q)).ravel()
            assert close(p, arm.point_position(q, link, x), 1e-12, scale=1.0)


@pytest.mark.parametrize("modes, stiffening", [((2, 2), True), ((2, 2), False), ((0, 3, 1), True), ((4,), True)])
def test_jacobians_equal_the_exact_derivatives(functions, modes, stiffening):
    arm, f = functions(modes, stiffening)[:2]
    N = arm.dof
    x, u = ca.SX.sym("x", 2 * N), ca.SX.sym("u", arm.n_links)
    xdot = f(x, u)
    J = ca.Function("J", [x, u], [ca.jacobian(xdot, x), ca.jacobian(xdot, u)])
    rng = np.random.default_rng(7)
    for _ in range(2):
        q, qd, tau = random_state(arm, rng)
        Jx, Ju = (num(v) for v in J(np.r_[q, qd], tau))
        aq, av, au = arm.forward_dynamics_derivatives(q, qd, tau)
        ref = np.hstack([aq, av, au])
        assert close(np.hstack([Jx, Ju])[N:], ref, 1e-10)
        assert np.array_equal(Jx[:N], np.hstack([np.zeros((N, N)), np.eye(N)]))


@pytest.mark.parametrize("modes, stiffening", [((2, 2), True), ((0, 3, 1), False)])
def test_rk4_step_equals_arm_step(modes, stiffening):
    arm = make_arm(modes, stiffening)
    N, n = arm.dof, arm.n_links
    dt = 0.5 * flexarm.stable_step(arm, "rk4") if hasattr(flexarm, "stable_step") else 1e-3
    rng = np.random.default_rng(11)
    q, qd, tau = random_state(arm, rng)
    x0 = np.r_[q, qd]
    step = fc.rk4_step(arm, dt)
    assert close(num(step(x0, tau)).ravel(), arm.step(x0, tau, dt), 1e-10)
    x, u = ca.SX.sym("x", 2 * N), ca.SX.sym("u", n)
    J = ca.Function("J", [x, u], [ca.jacobian(step(x, u), x), ca.jacobian(step(x, u), u)])
    A, B = (num(v) for v in J(x0, tau))
    A_ref, B_ref = arm.step_derivatives(x0, tau, dt)
    assert close(A, A_ref, 1e-10)
    assert close(B, B_ref, 1e-10)
    two = fc.rk4_step(arm, 2 * dt, substeps=2)
    assert close(num(two(x0, tau)).ravel(), arm.step(arm.step(x0, tau, dt), tau, dt), 1e-10)


def pinned(arm, payload=None, hub_values=None, gravity=None, friction=None, zeta=None, ei_scale=None):
    """The arm with its links' tip bodies pinned (tip_mass/tip_inertia) to the given arm's defaults and
    changed parameters: the mode shapes then stay the same (they depend only on the tip-body ratios)."""
    links = []
    for i, link in enumerate(arm.links):
        m_l, j_l = arm.default_tip_body(i) if link.tip_mass is None else (link.tip_mass, link.tip_inertia)
        z = link.damping_ratio if zeta is None else zeta[i]
        ei = link.flexural_rigidity * (1.0 if ei_scale is None else ei_scale[i])
        links.append(flexarm.Link(length=link.length, mass_per_length=link.mass_per_length, flexural_rigidity=ei,
                                  modes=link.modes, damping_ratio=z, tip_mass=m_l, tip_inertia=j_l))
    hubs = []
    for i, h in enumerate(arm.hubs):
        mass, inertia = (h.mass, h.inertia) if hub_values is None else hub_values[i]
        hubs.append(flexarm.Hub(mass=mass, inertia=inertia, friction=h.friction if friction is None else friction[i]))
    return flexarm.Arm(links, hubs, arm.payload if payload is None else flexarm.Payload(*payload),
                       gravity=arm.gravity if gravity is None else gravity,
                       geometric_stiffening=arm.geometric_stiffening)


PARAMS = ["gravity", "hubs[1].friction", "links[0].modal_damping[1]", "links[2].modal_damping[0]",
          "links[0].rigidity_scale", "links[2].rigidity_scale", "payload.mass", "payload.inertia", "hubs[1].mass",
          "hubs[2].inertia"]


def variant(arm, name, s):
    """The pinned arm with parameter `name` moved by s (c = 2ζω held while EI moves ω)."""
    g = np.array(arm.gravity)
    fr = [h.friction for h in arm.hubs]
    zeta = [[float(v) for v in np.broadcast_to(link.damping_ratio, link.modes)] for link in arm.links]
    ei = [1.0] * arm.n_links
    hv = [[h.mass, h.inertia] for h in arm.hubs]
    pay = [arm.payload.mass, arm.payload.inertia]
    if name.startswith("gravity"):
        g[int(name.endswith("y"))] += s
    elif name.endswith(".friction"):
        fr[int(name[5])] += s
    elif ".modal_damping" in name:
        link, j = int(name[6]), int(name.split("[")[2][0])
        zeta[link][j] += s / (2.0 * arm.modes(link).omega[j])
    elif name.endswith("rigidity_scale"):
        link = int(name[6])
        ei[link] += s
        zeta[link] = [z / np.sqrt(ei[link]) for z in zeta[link]]
    elif name.startswith("payload"):
        pay[int(name.endswith("inertia"))] += s
    else:
        hv[int(name[5])][int(name.endswith("inertia"))] += s
    return pinned(arm, payload=pay, hub_values=hv, gravity=g, friction=fr, zeta=zeta, ei_scale=ei)


@pytest.mark.parametrize("stiffening", [True, False])
def test_parameter_jacobian(stiffening):
    arm = pinned(make_arm((2, 0, 3), stiffening))
    N, n = arm.dof, arm.n_links
    f = fc.dynamics(arm, params=PARAMS)
    p0 = fc.nominal_parameters(arm, PARAMS)
    names = ["gravity_x", "gravity_y"] + PARAMS[1:]
    assert len(p0) == len(names) and p0[1] == -9.81 and p0[5] == 1.0
    rng = np.random.default_rng(5)
    q, qd, tau = random_state(arm, rng)
    x0 = np.r_[q, qd]
    # At nominal p the function is the arm.
    assert close(num(f(x0, tau, p0)).ravel()[N:], arm.forward_dynamics(q, qd, tau), 1e-12)
    x, u, p = ca.SX.sym("x", 2 * N), ca.SX.sym("u", n), ca.SX.sym("p", len(p0))
    Jp = num(ca.Function("Jp", [x, u, p], [ca.jacobian(f(x, u, p), p)])(x0, tau, p0))[N:]
    # Closed form for the parameters outside the inertia: ∂q̈/∂π = −M⁻¹ ∂(K q + D q̇ + G)/∂π.
    M = arm.mass_matrix(q)
    K = np.diag(arm.stiffness_matrix())
    dF = np.zeros((N, 7))
    dF[:, 0] = arm.with_gravity((1.0, 0.0)).gravity_forces(q)
    dF[:, 1] = arm.with_gravity((0.0, 1.0)).gravity_forces(q)
    dF[1, 2] = qd[1]
    dF[n + 1, 3] = qd[n + 1]
    dF[arm.mode_index(2), 4] = qd[arm.mode_index(2)]
    for col, link in ((5, 0), (6, 2)):
        k, m = arm.mode_index(link), arm.mode_count(link)
        dF[k : k + m, col] = K[k : k + m] * q[k : k + m]
    assert close(Jp[:, :7], -np.linalg.solve(M, dF), 1e-10)
    # Central differences of rebuilt arms (tip bodies pinned: the same basis), every parameter.
    fd = np.zeros_like(Jp)
    for k, name in enumerate(names):
        h = 1e-5 * max(abs(p0[k]), 1e-2)
        fd[:, k] = (variant(arm, name, h).forward_dynamics(q, qd, tau)
                    - variant(arm, name, -h).forward_dynamics(q, qd, tau)) / (2 * h)
    assert close(Jp, fd, 1e-6)


def test_parameters_in_every_function():
    arm = make_arm((2, 1), False)
    N = arm.dof
    names = ["gravity_y", "hubs[0].friction"]
    p0 = fc.nominal_parameters(arm, names)
    q, qd, tau = random_state(arm, np.random.default_rng(2))
    qdd = np.linspace(-1, 1, N)
    assert close(num(fc.inverse_dynamics(arm, names)(q, qd, qdd, p0)).ravel(), arm.inverse_dynamics(q, qd, qdd), 1e-12)
    assert close(num(fc.mass_matrix(arm, names)(q, p0)), arm.mass_matrix(q), 1e-12)
    kin, pot = fc.energy(arm, names)(q, qd, p0)
    assert close([float(kin), float(pot)], arm.energy(q, qd), 1e-12)
    # Potential: linear in gravity, −gᵀ(first moment): at g_y = 0 it is the elastic energy only.
    assert abs(float(fc.energy(arm, names)(q, qd, [0.0, 0.0])[1]) - 0.5 * q @ arm.stiffness_matrix() @ q) < 1e-12
    step = fc.rk4_step(arm, 1e-3, params=names)
    assert close(num(step(np.r_[q, qd], tau, p0)).ravel(), arm.step(np.r_[q, qd], tau, 1e-3), 1e-10)


def test_generated_c_gives_the_same_numbers(tmp_path):
    arm = make_arm((2, 2), True)
    N = arm.dof
    f = fc.dynamics(arm)
    x, u = ca.SX.sym("x", 2 * N), ca.SX.sym("u", 2)
    jac = ca.Function("flexarm_dynamics_jac", [x, u], [ca.jacobian(f(x, u), ca.vertcat(x, u))])
    cg = ca.CodeGenerator("flexarm_gen.c")
    cg.add(f)
    cg.add(jac)
    src = Path(cg.generate(str(tmp_path) + "/"))
    so = tmp_path / "flexarm_gen.so"
    cc = sysconfig.get_config_var("CC") or "gcc"
    subprocess.run([cc.split()[0], "-O2", "-shared", "-fPIC", str(src), "-o", str(so), "-lm"], check=True)
    f_c, jac_c = ca.external("flexarm_dynamics", str(so)), ca.external("flexarm_dynamics_jac", str(so))
    rng = np.random.default_rng(9)
    for _ in range(3):
        q, qd, tau = random_state(arm, rng)
        xv = np.r_[q, qd]
        assert close(num(f_c(xv, tau)), num(f(xv, tau)), 1e-13)
        assert close(num(jac_c(xv, tau)), num(jac(xv, tau)), 1e-13)


def test_bad_input():
    arm = make_arm((2,), True)
    with pytest.raises(ValueError, match="arm"):
        fc.dynamics("not an arm")
    with pytest.raises(ValueError, match=r"'payload.mss'"):
        fc.dynamics(arm, params=["gravity", "payload.mss"])
    with pytest.raises(ValueError, match=r"'hubs\[3\].friction'"):
        fc.energy(arm, params=["hubs[3].friction"])
    with pytest.raises(ValueError, match="params"):
        fc.dynamics(arm, params="gravity")
    with pytest.raises(ValueError, match="params"):
        fc.dynamics(arm, params=["gravity_x", "gravity"])  # gravity_x twice
    for unordered in ({"gravity_y"}, {"gravity_y": 1.0}):
        with pytest.raises(ValueError, match="has no order"):
            fc.dynamics(arm, params=unordered)
    for dt in (0.0, -1e-3, float("nan"), "0.1"):
        with pytest.raises(ValueError, match="dt"):
            fc.rk4_step(arm, dt)
    with pytest.raises(ValueError, match="dt.*substeps"):
        fc.rk4_step(arm, 1.0)  # far above RK4's stable step for this arm
    fc.rk4_step(arm, 1.0, check_stability=False)
    with pytest.raises(ValueError, match="substeps"):
        fc.rk4_step(arm, 1e-3, substeps=0)
    with pytest.raises(ValueError, match="link"):
        fc.point(arm, 1, 0.1)
    with pytest.raises(ValueError, match="x = "):
        fc.point(arm, 0, 2.0)


def test_import_without_casadi_names_the_extra():
    code = (
        "import sys; sys.modules['casadi'] = None\n"
        "import flexarm\n"
        "try:\n"
        "    import flexarm.casadi\n"
        "except ImportError as e:\n"
        "    print(e)\n"
    )
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert "pip install 'flexarm[casadi]'" in out.stdout


def test_the_first_example_of_the_docs_runs():
    text = (ROOT / "docs" / "casadi.md").read_text()
    block = text.split("```python\n", 1)[1].split("```", 1)[0]
    exec(compile(block, "docs/casadi.md", "exec"), {})


def test_the_acados_recipe_builds_its_expressions():
    """acados is not on PyPI: the recipe runs with a stand-in AcadosModel (a plain record)."""
    text = (ROOT / "docs" / "casadi.md").read_text()
    recipe = text.split("## acados", 1)[1].split("```\n", 1)[1].split("```", 1)[0]
    recipe = recipe.replace("from acados_template import AcadosModel", "class AcadosModel:\n    pass")
    scope = {"arm": make_arm((2, 2), True)}
    exec(compile(recipe, "docs/casadi.md (acados)", "exec"), scope)
    model = scope["model"]
    for expr in (model.f_expl_expr, model.f_impl_expr):
        assert isinstance(expr, ca.SX) and expr.shape == (12, 1)
    assert {str(v) for v in ca.symvar(model.f_expl_expr)} >= {str(v) for v in ca.symvar(model.p)}


def test_every_geometric_level_of_this_build():
    """A third level (geometry='exact': exact tip rotation and curvature), where the build has it."""
    base = make_arm((2, 1), True)
    try:
        arm = flexarm.Arm([flexarm.Link(length=l.length, mass_per_length=l.mass_per_length,
                                        flexural_rigidity=l.flexural_rigidity, modes=l.modes,
                                        damping_ratio=l.damping_ratio) for l in base.links],
                          base.hubs, base.payload, gravity=base.gravity, geometry="exact")
    except TypeError:
        pytest.skip("this build has the linear and stiffened levels only (both covered above)")
    N = arm.dof
    q, qd, tau = random_state(arm, np.random.default_rng(4))
    assert close(num(fc.dynamics(arm)(np.r_[q, qd], tau)).ravel()[N:], arm.forward_dynamics(q, qd, tau), 1e-12)
    qdd = np.linspace(-1.0, 1.0, N)
    assert close(num(fc.inverse_dynamics(arm)(q, qd, qdd)).ravel(), arm.inverse_dynamics(q, qd, qdd), 1e-12)
    assert close([float(v) for v in fc.energy(arm)(q, qd)], arm.energy(q, qd), 1e-12)
    x, u = ca.SX.sym("x", 2 * N), ca.SX.sym("u", 2)
    J = num(ca.Function("J", [x, u], [ca.jacobian(fc.dynamics(arm)(x, u), x)])(np.r_[q, qd], tau))[N:]
    aq, av, _ = arm.forward_dynamics_derivatives(q, qd, tau)
    assert close(J, np.hstack([aq, av]), 1e-10)
