"""flexarm.envs: the Gymnasium environments and their C++ vector stepper.

Checked against independent truth where there is one: the dynamics inside an
episode against flexarm.simulate with the applied torques as a zero-order-hold
Table (the same method and step); the end effector and strain sensors against
Arm.end_effector and the linear sensor matrix; the vector environment's copies
against single environments with the same seeds and actions; Gymnasium's own
checker. Bad input must raise the errors Gymnasium users expect, and a
diverging episode must end truncated with the reason, never crash.
"""

from __future__ import annotations

import os
import subprocess
import sys

import numpy as np
import pytest

gym = pytest.importorskip("gymnasium")

import flexarm  # noqa: E402
import flexarm.envs  # noqa: E402
from flexarm.envs import ENV_IDS, FlexArmEnv, FlexArmVectorEnv  # noqa: E402

PRESET = "deluca-siciliano-1991"


def run(env, actions, seed):
    """(observations, rewards, terminated, truncated) of an episode stepped with `actions`, resetting on end."""
    obs, _ = env.reset(seed=seed)
    out = [(obs, 0.0, False, False)]
    for a in actions:
        o, r, term, trunc, _ = env.step(a)
        out.append((o, r, term, trunc))
        if term or trunc:
            o, _ = env.reset()
            out.append((o, 0.0, False, False))
    return out


def random_actions(env, count, seed=0):
    rng = np.random.default_rng(seed)
    lim = env.action_space.high
    return [rng.uniform(-lim, lim).astype(np.float32) for _ in range(count)]


# -- registration and Gymnasium's checker --------------------------------------

@pytest.mark.parametrize("env_id", sorted(ENV_IDS))
def test_check_env_passes(env_id):
    from gymnasium.utils.env_checker import check_env

    env = gym.make(env_id, model=PRESET, render_mode="rgb_array")
    check_env(env.unwrapped, skip_render_check=False)
    frame = env.unwrapped.render()
    assert frame.shape == (400, 400, 3) and frame.dtype == np.uint8
    assert (frame != 255).any(axis=2).sum() > 200  # the arm is drawn


@pytest.mark.parametrize("options", [
    dict(action_type="torque_rate", randomize={"payload_mass": (0.05, 0.2)}, observation_noise=1e-3, action_delay=1),
    dict(method="dopri5", sensors=("strain", "torques", "modal"), strain_points=[(0, 0.1, 0.01)],
         geometric_stiffening=False),
    dict(method="generalized_alpha", rho_inf=0.6, substeps=1, geometry="linear"),
])
def test_check_env_passes_with_options(options):
    from gymnasium.utils.env_checker import check_env

    check_env(gym.make("flexarm/RestToRest-v0", model=PRESET, **options).unwrapped)


def test_model_given_as_a_file_path_or_an_arm(tmp_path):
    path = tmp_path / "arm.toml"
    flexarm.load_model(PRESET).to_toml(path)
    by_path = FlexArmEnv("TipReach", model=str(path))
    by_arm = FlexArmEnv("TipReach", model=flexarm.load_model(PRESET).arm)
    assert np.array_equal(by_path.reset(seed=2)[0], by_arm.reset(seed=2)[0])


def test_make_vec_uses_the_vector_entry_point():
    envs = gym.make_vec("flexarm/RestToRest-v0", num_envs=3, vectorization_mode="vector_entry_point", model=PRESET)
    assert isinstance(envs.unwrapped, FlexArmVectorEnv)
    assert envs.metadata["autoreset_mode"] == gym.vector.AutoresetMode.NEXT_STEP
    obs, _ = envs.reset(seed=0)
    assert obs.shape == (3,) + envs.single_observation_space.shape
    obs, r, term, trunc, _ = envs.step(envs.action_space.sample())
    assert obs.dtype == np.float32 and r.shape == (3,) and term.dtype == bool
    assert envs.observation_space.contains(obs)


def test_module_prefix_imports_the_environments():
    env = gym.make("flexarm.envs:flexarm/TipReach-v0")
    assert isinstance(env.unwrapped, FlexArmEnv)


def test_import_flexarm_works_without_gymnasium():
    code = ("import sys; sys.modules['gymnasium'] = None\n"
            "import flexarm\n"
            "try:\n    import flexarm.envs\nexcept ImportError as e:\n    print('ERR', e)\n")
    env = dict(os.environ, PYTHONPATH=os.pathsep.join(sys.path))
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, env=env, timeout=120)
    assert out.returncode == 0, out.stderr
    assert "ERR" in out.stdout and "flexarm[gym]" in out.stdout


# -- determinism and the vector environment -------------------------------------

OPTIONS = dict(model=PRESET, randomize={"payload_mass": (0.05, 0.2), "flexural_rigidity_scale": (0.8, 1.2),
                                        "damping_ratio": (0.0, 0.02), "hub_friction": (0.0, 0.01)},
               observation_noise=1e-3, action_delay=2, max_episode_steps=15)


@pytest.mark.parametrize("task", ["RestToRest", "TipReach"])
def test_same_seed_same_episodes(task):
    a, b = FlexArmEnv(task, **OPTIONS), FlexArmEnv(task, **OPTIONS)
    actions = random_actions(a, 40)
    ra, rb = run(a, actions, seed=7), run(b, actions, seed=7)
    for x, y in zip(ra, rb):
        assert np.array_equal(x[0], y[0]) and x[1:] == y[1:]
    rc = run(FlexArmEnv(task, **OPTIONS), actions, seed=8)
    assert not np.array_equal(ra[0][0], rc[0][0])


@pytest.mark.parametrize("task,extra", [("RestToRest", {}), ("TipReach", {"target_motion": "circle"}),
                                        ("RestToRest", {"action_type": "torque_rate"})])
def test_vector_copies_equal_single_envs(task, extra):
    C, seed, steps = 3, 11, 40
    venv = FlexArmVectorEnv(C, task, threads=2, **OPTIONS, **extra)
    singles = [FlexArmEnv(task, **OPTIONS, **extra) for _ in range(C)]
    rng = np.random.default_rng(1)
    lim = venv.single_action_space.high
    actions = [rng.uniform(-lim, lim, size=(C, len(lim))) for _ in range(steps)]
    obs, _ = venv.reset(seed=seed)
    expected = [s.reset(seed=seed + k)[0] for k, s in enumerate(singles)]
    assert np.array_equal(obs, np.stack(expected))
    ended = [False] * C
    for a in actions:
        obs, rew, term, trunc, _ = venv.step(a)
        for k, s in enumerate(singles):
            if ended[k]:  # next-step autoreset: this step resets copy k
                o, r, te, tr = s.reset()[0], 0.0, False, False
            else:
                o, r, te, tr, _ = s.step(a[k])
            ended[k] = te or tr
            assert np.array_equal(obs[k], o) and rew[k] == r and term[k] == te and trunc[k] == tr, k
    # the copies ran different (randomised) arms
    assert len({venv.engine.arms[k].payload.mass for k in range(C)}) == C


def test_vector_reset_takes_one_seed_per_copy():
    venv = FlexArmVectorEnv(2, "TipReach", model=PRESET)
    obs, _ = venv.reset(seed=[5, 9])
    single = FlexArmEnv("TipReach", model=PRESET)
    assert np.array_equal(obs[1], single.reset(seed=9)[0])
    with pytest.raises(ValueError, match="one per copy"):
        venv.reset(seed=[1, 2, 3])


def test_vector_results_do_not_depend_on_threads():
    out = []
    for threads in (1, 2):
        venv = FlexArmVectorEnv(5, "RestToRest", threads=threads, model=PRESET)
        venv.reset(seed=3)
        a = np.full((5, 2), 0.3)
        out.append(venv.step(a)[0])
    assert np.array_equal(out[0], out[1])


@pytest.mark.parametrize("randomize", [None, {"payload_mass": (0.0, 0.2)}])
def test_vector_episodes_with_noise_and_autoresets_do_not_depend_on_threads(randomize):
    # Observations (with their noise), rewards and the ends of episodes are computed on the threads
    # that step the copies, and copies reset with one arm share it: none of that may change a bit.
    C, steps = 7, 60
    rng = np.random.default_rng(4)
    actions = [rng.uniform(-0.5, 0.5, size=(C, 2)) for _ in range(steps)]
    runs = []
    for threads in (1, 2):
        venv = FlexArmVectorEnv(C, "RestToRest", threads=threads, model=PRESET, observation_noise=1e-3,
                                max_episode_steps=17, randomize=randomize)
        obs, _ = venv.reset(seed=21)
        rows = [np.hstack([obs, np.zeros((C, 3))])]
        for a in actions:
            obs, rew, term, trunc, _ = venv.step(a)
            rows.append(np.hstack([obs, rew[:, None], term[:, None], trunc[:, None]]))
        runs.append(np.array(rows))
        assert venv.engine.core.steps(0) == steps - 3 * 18 and trunc.sum() == 0
    assert np.array_equal(runs[0], runs[1])
    assert np.any(runs[0][1:, :, -1])  # episodes ended by the time limit, and restarted


# -- the dynamics: an episode equals simulate with a zero-order-hold table ------

@pytest.mark.parametrize("method,geometry,action_type,substeps", [
    ("rk4", "stiffened", "torque", None), ("rk4", "linear", "torque", None), ("rk4", "exact", "torque", None),
    ("rk4", "stiffened", "torque_rate", None), ("dopri5", "stiffened", "torque", None),
    ("generalized_alpha", "stiffened", "torque", None), ("generalized_alpha", "linear", "torque", 1)])
def test_episode_equals_simulate_with_zero_order_hold(method, geometry, action_type, substeps):
    env = FlexArmEnv("RestToRest", model=PRESET, method=method, geometry=geometry, substeps=substeps,
                     action_type=action_type, rtol=1e-9, atol=1e-11, max_episode_steps=1000,
                     sensors=("tip_deflections", "end_effector", "modal"))
    env.reset(seed=5)
    q0, qd0 = env.state
    arm, h = env.arm, env.engine.h
    K = 30
    taus, states = [], []
    for a in random_actions(env, K, seed=2):
        env.step(a)
        taus.append(env.torque)
        states.append(np.concatenate(env.state))
    taus, states = np.array(taus), np.array(states)
    assert arm.geometry == geometry
    if method != "dopri5":
        m = env.engine.core.substeps(0)
        dt = env.substep
        if substeps is None and method == "generalized_alpha":  # chosen by the rk4 rule: the same substep
            rk4 = FlexArmEnv("RestToRest", model=PRESET, geometry=geometry)
            rk4.reset(seed=5)
            assert m == rk4.engine.core.substeps(0) == 3
        if substeps is not None:
            assert m == substeps
        times = np.arange(K) * m * dt  # the switch times on simulate's own grid k dt
        traj = flexarm.simulate(arm, [flexarm.Table(times, taus[:, j], hold=True) for j in range(arm.n_links)],
                                t_end=K * m * dt, dt=dt, q0=q0, qd0=qd0, method=method, record_every=m)
    else:
        times = np.arange(K) * h
        traj = flexarm.simulate(arm, [flexarm.Table(times, taus[:, j], hold=True) for j in range(arm.n_links)],
                                t_end=K * h, dt=h, q0=q0, qd0=qd0, method="dopri5", rtol=1e-9, atol=1e-11)
    sim = np.hstack([traj.q, traj.qd])[1:]
    assert sim.shape == states.shape
    scale = np.abs(states).max(axis=0) + 1e-3
    assert np.max(np.abs(sim - states) / scale) < 1e-11
    assert np.abs(taus).max() > 0.1  # the torques did something


def test_sensors_follow_the_exact_kinematics_and_the_strain_definition():
    depth = 0.01
    env = FlexArmEnv("TipReach", model=PRESET, sensors=("end_effector", "strain", "tip_deflections"),
                     strain_points=[(0, 0.0, depth), (1, 0.2, depth)])
    env.reset(seed=1)
    for a in random_actions(env, 20, seed=4):
        obs, *_ = env.step(a)
    q, qd = env.state
    names = env.observation_names
    get = {name: float(v) for name, v in zip(names, obs)}
    ee = env.arm.end_effector(q)
    assert get["end_effector[0]"] == pytest.approx(ee[0], abs=1e-6)
    assert get["end_effector[1]"] == pytest.approx(ee[1], abs=1e-6)
    x = np.concatenate([q, qd])
    for s, (link, xs) in enumerate([(0, 0.0), (1, 0.2)]):
        C = flexarm.sensor_matrix(env.arm, "strain", link=link, x=xs, depth=depth)
        assert get[f"strain[{s}]"] == pytest.approx(float((C @ x)[0]), rel=1e-5, abs=1e-9)
    assert abs(get["strain[0]"]) > 1e-7  # the links bent


# -- zero-order-hold tables and torque limits ------------------------------------

def test_hold_table_is_piecewise_constant():
    t = flexarm.Table([0.0, 0.5, 1.0], [1.0, -2.0, 3.0], hold=True)
    assert t.hold and not flexarm.Table([0.0, 1.0], [0.0, 1.0]).hold
    np.testing.assert_array_equal(t(np.array([-1.0, 0.0, 0.49, 0.5, 0.99, 1.0, 5.0])),
                                  [1.0, 1.0, 1.0, -2.0, -2.0, 3.0, 3.0])
    assert t.rate(0.3) == 0.0
    np.testing.assert_array_equal(t.breakpoints, [0.0, 0.5, 1.0])
    import pickle

    assert pickle.loads(pickle.dumps(t)).hold
    with pytest.raises(ValueError, match="hold"):
        flexarm.Table([0.0], [1.0], hold=1)


def test_hold_table_drives_a_rigid_link_exactly():
    # One rigid link (no modes): J θ̈ = τ, so under a piecewise-constant τ the
    # angle is a piecewise parabola, which RK4 integrates exactly.
    J_h, rho, l, m_p, J_p = 0.1, 0.2, 0.5, 0.1, 0.0005
    arm = flexarm.Arm([flexarm.Link(l, rho, 1.0, modes=0)], [flexarm.Hub(0.0, J_h)], flexarm.Payload(m_p, J_p))
    J = J_h + rho * l ** 3 / 3 + m_p * l ** 2 + J_p
    times, values = np.array([0.0, 0.1, 0.25, 0.4]), np.array([0.3, -0.5, 0.2, 0.0])
    traj = flexarm.simulate(arm, [flexarm.Table(times, values, hold=True)], t_end=0.6, dt=0.01, method="rk4")
    th, w, t_prev = 0.0, 0.0, 0.0
    expected = []
    for t in traj.t:
        k = np.searchsorted(times, t, side="right") - 1
        # advance the analytic state piece by piece up to t
        while t_prev < t - 1e-15:
            kk = np.searchsorted(times, t_prev, side="right") - 1
            t_next = min(t, times[kk + 1] if kk + 1 < len(times) else np.inf)
            a = values[kk] / J
            dt = t_next - t_prev
            th, w, t_prev = th + w * dt + 0.5 * a * dt ** 2, w + a * dt, t_next
        expected.append(th)
    np.testing.assert_allclose(traj.q[:, 0], expected, rtol=1e-12, atol=1e-14)


def test_torque_limits_on_hubs_and_model_files(tmp_path):
    hub = flexarm.Hub(1.0, 0.1, 0.0, torque_limit=2.5)
    assert hub.torque_limit == 2.5 and np.isinf(flexarm.Hub().torque_limit)
    for bad in (0.0, -1.0, float("nan")):
        with pytest.raises(ValueError, match="torque_limit"):
            flexarm.Hub(torque_limit=bad)
    model = flexarm.load_model(PRESET)
    assert np.all(np.isfinite(model.arm.torque_limits))
    arm = model.arm.with_torque_limits([1.5, None])
    np.testing.assert_array_equal(arm.torque_limits, [1.5, np.inf])
    text = arm.to_toml()
    back = flexarm.Arm.from_dict(__import__("tomllib").loads(text))
    np.testing.assert_array_equal(back.torque_limits, [1.5, np.inf])
    import pickle

    np.testing.assert_array_equal(pickle.loads(pickle.dumps(arm)).torque_limits, [1.5, np.inf])
    data = model.to_dict()
    data["hubs"][1]["torque_limit"] = 0.0
    with pytest.raises(flexarm.ModelFileError, match=r"hubs\[1\]\.torque_limit"):
        flexarm.model_file.model_from_dict(data)
    # simulate never clips: a torque above the limit is applied as it is
    traj = flexarm.simulate(arm, [3.0, 0.0], t_end=0.01, dt=1e-3)
    assert np.all(traj.tau[:, 0] == 3.0)


def test_model_file_hold_table_round_trip():
    spec = flexarm.model_file.make_torque({"type": "table", "times": [0.0, 1.0], "values": [1.0, 2.0],
                                           "hold": True})
    assert spec.hold and spec(0.5) == 1.0


# -- bad input and divergence ----------------------------------------------------

def test_bad_actions_raise_value_errors():
    env = FlexArmEnv("RestToRest", model=PRESET)
    with pytest.raises(gym.error.ResetNeeded):
        env.step(np.zeros(2))
    env.reset(seed=0)
    with pytest.raises(ValueError, match="shape"):
        env.step(np.zeros(3))
    with pytest.raises(ValueError, match="NaN"):
        env.step(np.array([np.nan, 0.0]))
    with pytest.raises(TypeError, match=r"action = \['a', 'b'\] is invalid"):
        env.step(["a", "b"])
    venv = FlexArmVectorEnv(2, "RestToRest", model=PRESET)
    venv.reset(seed=0)
    with pytest.raises(ValueError, match=r"\(2, 2\)"):
        venv.step(np.zeros(2))
    # out-of-range actions are clipped to the torque limits
    obs, *_ = env.step(np.array([1e6, -1e6]))
    np.testing.assert_array_equal(env.torque, [env.engine.torque_limits[0], -env.engine.torque_limits[1]])


@pytest.mark.parametrize("kwargs,match", [
    ({"control_dt": -0.01}, "control_dt"),
    ({"torque_limit": 0.0}, "torque_limit"),
    ({"torque_limit": [1.0, 2.0, 3.0]}, "torque_limit"),
    ({"randomize": {"payload_mass": (-0.1, 0.2)}}, "payload_mass"),
    ({"randomize": {"flexural_rigidity_scale": (0.0, 1.0)}}, "flexural_rigidity_scale"),
    ({"randomize": {"stiffness": (1, 2)}}, "stiffness"),
    ({"sensors": ("tip_deflections", "sonar")}, "sonar"),
    ({"sensors": ("strain",)}, "strain_points"),
    ({"strain_points": [(0, 0.1, 0.01)]}, "strain_points are given but sensors do not include 'strain'"),
    ({"control_dt": "a"}, "control_dt"),
    ({"control_dt": None}, "control_dt"),
    ({"render_size": 0}, "render_size"),
    ({"render_size": 0.5}, "render_size"),
    ({"render_size": -5}, "render_size"),
    ({"strain_points": [(5, 0.1, 0.01)], "sensors": ("strain",)}, r"strain\[0\]\.link"),
    ({"action_delay": -1}, "action_delay"),
    ({"observation_noise": -1.0}, "observation_noise"),
    ({"method": "leapfrog"}, "method"),
    ({"substep_safety": 2.0}, "substep_safety"),
    ({"method": "generalized_alpha", "rho_inf": 1.5}, "rho_inf"),
    ({"geometry": "curved"}, "geometry"),
    ({"geometry": "exact", "geometric_stiffening": True}, "geometry"),
    ({"joint_range": [(1.0, 0.0)]}, "joint_range"),
    ({"reward_weights": {"speed": 1.0}}, "speed"),
    ({"model": "no-such-preset"}, "no-such-preset"),
])
def test_out_of_range_parameters_raise_value_errors(kwargs, match):
    kwargs = dict({"model": PRESET}, **kwargs)
    with pytest.raises(ValueError, match=match):
        FlexArmEnv("RestToRest", **kwargs)


def test_one_sensor_name_is_one_sensor():
    # a plain string used to be read letter by letter ("sensors: 't' is unknown")
    one = FlexArmEnv("RestToRest", model=PRESET, sensors="tip_deflections")
    listed = FlexArmEnv("RestToRest", model=PRESET, sensors=("tip_deflections",))
    assert one.observation_names == listed.observation_names
    assert any("tip" in name for name in one.observation_names)


def test_model_without_limits_needs_torque_limit():
    arm = flexarm.load_model(PRESET).arm.with_torque_limits(None)
    with pytest.raises(ValueError, match="torque_limit"):
        FlexArmEnv("RestToRest", model=arm)
    env = FlexArmEnv("RestToRest", model=arm, torque_limit=0.5)
    np.testing.assert_array_equal(env.action_space.high, [0.5, 0.5])


def test_diverging_episode_ends_truncated_with_the_reason():
    env = FlexArmEnv("RestToRest", model=PRESET, control_dt=0.05, substeps=1, max_episode_steps=400)  # 3x the stable step
    env.reset(seed=0)
    for k in range(400):
        obs, r, term, trunc, info = env.step(env.action_space.high)
        assert np.all(np.isfinite(obs)) and np.isfinite(r)
        if term or trunc:
            break
    assert trunc and not term and info["truncation_reason"] == "diverged"
    assert "diverged" in info["error"] and k < 399
    venv = FlexArmVectorEnv(2, "RestToRest", model=PRESET, control_dt=0.05, substeps=1, max_episode_steps=400)
    venv.reset(seed=0)
    for _ in range(400):
        obs, r, term, trunc, info = venv.step(np.tile(venv.single_action_space.high, (2, 1)))
        assert np.all(np.isfinite(obs))
        if trunc.any():
            break
    assert "diverged" in list(info["truncation_reason"])


def test_randomization_draws_within_bounds_and_rebuilds_the_arm():
    env = FlexArmEnv("RestToRest", model=PRESET, randomize={"payload_mass": (0.3, 0.4),
                                                            "flexural_rigidity_scale": {"loguniform": (2.0, 3.0)}})
    base = flexarm.load_model(PRESET).arm
    h = env.engine.h
    for seed in range(4):
        env.reset(seed=seed)
        p = env.parameters
        assert 0.3 <= p["payload_mass"] <= 0.4 and 2.0 <= p["flexural_rigidity_scale"] <= 3.0
        assert env.arm.payload.mass == p["payload_mass"]
        assert env.arm.links[0].flexural_rigidity == pytest.approx(base.links[0].flexural_rigidity
                                                                  * p["flexural_rigidity_scale"])
        # the substep is chosen from this episode's own arm: the fewest substeps within 0.25 of its stable step
        m = env.engine.core.substeps(0)
        limit = 0.25 * flexarm.stable_step(env.arm, "rk4")
        assert h / m <= limit and (m == 1 or limit < h / (m - 1))
        assert env.substep == h / m
    base_m = FlexArmEnv("RestToRest", model=PRESET).engine
    base_m.reset_copy(0, seed=0)
    assert base_m.core.substeps(0) < m  # a stiffer arm needs more substeps


def test_rewards_and_goal_observations_equal_the_numpy_formulas():
    """The C++ rewards and goal terms against the task classes' NumPy formulas (tasks.py)."""
    for task, extra in [("RestToRest", {}), ("TipReach", {"target_motion": "circle"}), ("TipReach", {})]:
        env = FlexArmEnv(task, model=PRESET, **extra)
        e = env.engine
        env.reset(seed=3)
        for a in random_actions(env, 25, seed=9):
            obs, r, *_ = env.step(a)
            out = e.outputs()
            s = e.sensor_arrays(out)
            t = np.array([e.core.steps(0) * e.h])
            r_py, _ = e.task.reward(e.goal, s, t, e.h, s["torques"] / e.torque_limits)
            assert r == pytest.approx(float(r_py[0]), rel=1e-12, abs=1e-15)
            np.testing.assert_allclose(obs[e.sensor_size:], e.task.goal_obs(e.goal, s, t)[0], rtol=1e-6, atol=1e-7)


def test_rest_to_rest_starts_at_rest_within_the_joint_range():
    env = FlexArmEnv("RestToRest", model=PRESET, joint_range=(-0.3, 0.4))
    for seed in range(5):
        obs, _ = env.reset(seed=seed)
        q, qd = env.state
        assert np.all((q[:2] >= -0.3) & (q[:2] <= 0.4)) and np.all(q[2:] == 0) and np.all(qd == 0)
        assert np.all((env.goal >= -0.3) & (env.goal <= 0.4))


def test_pd_baseline_beats_doing_nothing():
    """The documented PD baseline (docs/environments.md) reaches the goal; zero torque does not."""
    from flexarm.envs.baseline import pd_policy

    def episode(policy, seed):
        env = FlexArmEnv("RestToRest", model=PRESET)
        obs, _ = env.reset(seed=seed)
        total, done = 0.0, False
        while not done:
            obs, r, term, trunc, info = env.step(policy(obs))
            total += r
            done = term or trunc
        return total, term

    pd = pd_policy(n=2)
    for seed in (0, 1):
        ret_pd, ok = episode(pd, seed)
        ret_zero, _ = episode(lambda o: np.zeros(2), seed)
        assert ret_pd > ret_zero
