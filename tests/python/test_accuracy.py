"""The tolerance mode of simulate / simulate_batch / track and the run-time stability monitor
(docs/theory.md §11.1, §11.2).

Truth: converged references of an independent method (DOPRI5 at rtol 1e-12, its own error the
difference to rtol 1e-11) stored in tests/python/data/accuracy/ by bench/accuracy_references.py;
for track, a fine fixed-step run compared by Richardson's rule on a third step. The error of a
signal is max |s − r| over the run relative to max(range(r), floor) (floor 1e-6 m, rad, N m).
"""

from __future__ import annotations

import json
import re
import sys
from pathlib import Path

import numpy as np
import pytest

import flexarm

ROOT = Path(__file__).resolve().parents[2]
sys.path.insert(0, str(ROOT / "bench"))
import accuracy_cases as ac  # noqa: E402

DATA = Path(__file__).resolve().parent / "data" / "accuracy"
TOL = 1e-3


def load_reference(path: Path):
    with np.load(path, allow_pickle=False) as f:
        sig = {k[len("signal:"):]: f[k] for k in f.files if k.startswith("signal:")}
        return f["t"], sig, json.loads(str(f["reference_error"])), json.loads(str(f["case"]))


REFERENCES = sorted(DATA.glob("*.npz"))


def test_every_case_has_a_reference():
    names = {json.loads(str(np.load(p)["case"]))["name"] for p in REFERENCES}
    for preset in flexarm.presets.names() if hasattr(flexarm.presets, "names") else []:
        assert preset in names
    assert {"arm-b-2", "arm-b-6", "deluca-siciliano-1991", "steel-two-link", "three-link-aluminium"} <= names
    # arm B at every geometric level (stiffened is the default of the names above)
    assert {f"arm-b-{m}-{level}" for m in (2, 6) for level in ("linear", "exact")} <= names


@pytest.mark.parametrize("path", REFERENCES, ids=lambda p: p.stem)
def test_tolerance_mode_meets_the_target_and_estimates_its_error(path):
    t_ref, ref, ref_err, meta = load_reference(path)
    arm, torques, t_end = ac.case(meta["name"], meta["t_end"])
    tr = flexarm.simulate(arm, torques, t_end, tolerance=TOL)
    np.testing.assert_allclose(tr.t, t_ref, rtol=0, atol=1e-12)
    true = ac.relative_errors(ac.signals(tr), ref)
    est = tr.error_estimate
    assert set(est) == set(true)
    for name, e in true.items():
        assert ref_err[name] < 0.1 * TOL, f"{name}: the reference is not converged ({ref_err[name]:.2g})"
        assert e <= TOL, f"{name}: true error {e:.3g} above the tolerance"
        assert est[name] >= e / 3 - ref_err[name], f"{name}: estimate {est[name]:.3g} below a third of {e:.3g}"
        if e >= max(10 * ref_err[name], 0.1 * TOL):
            assert est[name] <= 3 * e, f"{name}: estimate {est[name]:.3g} above 3x the true error {e:.3g}"
    assert tr.max_error_estimate <= TOL
    # rk8 where RK4's stable step is below the 1 ms output spacing (steel: modes to 1,400 Hz;
    # arm B with 6 modes), rk4 where the output grid resolves every mode.
    fast = meta["name"].startswith(("steel-two-link", "arm-b-6"))
    assert flexarm.stable_step(arm, "rk4") < ac.OUTPUT_DT if fast else flexarm.stable_step(arm, "rk4") >= ac.OUTPUT_DT
    assert tr.metadata["method"] == ("rk8" if fast else "rk4") and tr.metadata["error_estimator"] == "richardson"
    assert tr.metadata["total_steps"] > tr.metadata["steps"] > 0
    assert min(tr.metadata["run_steps"]) == pytest.approx(tr.dt)  # the finest run is returned


def test_default_is_the_tolerance_mode_and_dt_keeps_the_fixed_step():
    arm, torques, _ = ac.case("arm-b-2")
    default = flexarm.simulate(arm, torques, 0.3)
    explicit = flexarm.simulate(arm, torques, 0.3, tolerance=1e-3)
    np.testing.assert_array_equal(default.q, explicit.q)
    assert default.tolerance == 1e-3 and default.error_estimate
    fixed = flexarm.simulate(arm, torques, 0.3, 1e-3)  # the old positional call: a fixed step
    assert fixed.tolerance is None and fixed.error_estimate is None
    assert fixed.metadata["steps"] == 300 and fixed.dt == 1e-3 and len(fixed) == 301
    spaced = flexarm.simulate(arm, torques, 0.3, output_dt=0.01)
    np.testing.assert_allclose(np.diff(spaced.t), 0.01, rtol=1e-9)


def test_output_spacing_is_made_to_divide_t_end():
    assert flexarm._core.output_spacing(1.0, 0.3) == pytest.approx(0.25)
    assert flexarm._core.output_spacing(3.0) == pytest.approx(1e-3)
    assert flexarm._core.output_spacing(0.05) == pytest.approx(5e-4)


def test_a_tighter_tolerance_is_met_too():
    arm, torques, _ = ac.case("arm-b-2")
    loose = flexarm.simulate(arm, torques, 1.5, tolerance=1e-3, method="rk4")
    tight = flexarm.simulate(arm, torques, 1.5, tolerance=1e-7, method="rk4")
    assert tight.max_error_estimate <= 1e-7 and tight.dt < loose.dt
    # the tight run as truth for the loose one: the estimate holds
    true = ac.relative_errors(ac.signals(loose), ac.signals(tight))
    for name, e in true.items():
        assert loose.error_estimate[name] >= e / 3


@pytest.mark.parametrize("tolerance", [0.0, -1e-3, float("nan"), 1e-12, 1.5])
def test_unreachable_tolerances_are_refused(tolerance):
    arm, torques, _ = ac.case("arm-b-2")
    with pytest.raises(ValueError, match="tolerance"):
        flexarm.simulate(arm, torques, 0.1, tolerance=tolerance)


def test_dt_and_tolerance_together_are_refused():
    arm, torques, _ = ac.case("arm-b-2")
    with pytest.raises(ValueError, match="both given"):
        flexarm.simulate(arm, torques, 0.1, 1e-3, tolerance=1e-3)
    with pytest.raises(ValueError, match="record_every"):
        flexarm.simulate(arm, torques, 0.1, record_every=2)
    with pytest.raises(ValueError, match="method"):
        flexarm.simulate(arm, torques, 0.1, method="dopri5")


def test_an_estimate_that_cannot_be_met_names_the_signal_and_the_time():
    # 1e-8 of the range on the steel preset needs far more than a budget of 20 000 steps
    arm, torques, _ = ac.case("steel-two-link")
    with pytest.raises(ValueError, match=r"cannot be reached.*error estimate of \S+ is .* at t = [0-9.]+ s"):
        flexarm.simulate(arm, torques, 0.1, tolerance=1e-8, max_steps=20_000, method="rk4")


@pytest.mark.parametrize("rigidity", [1e12, 1e300])
def test_a_link_too_stiff_for_an_explicit_method_names_the_stable_step(rigidity):
    # EI = 1e300: the steps per output interval overflowed a long and the first run was made at
    # one step per interval, refused as "dt = 0.001 is invalid", a step the user never gave
    arm = flexarm.Arm([flexarm.Link(length=0.5, mass_per_length=0.2, flexural_rigidity=rigidity, modes=2)],
                      [flexarm.Hub(inertia=0.01)])
    with pytest.raises(ValueError, match=r"tolerance = 0.001 cannot be reached with rk8: its stable step for the "
                                         r"arm's fastest mode is \S+ s.*rigid \(modes = 0\)") as err:
        flexarm.simulate(arm, [flexarm.BangBang(0.1, 0.5, 1.0)], 1.0)
    assert "dt = " not in str(err.value)


def test_generalized_alpha_base_method_and_the_batch():
    arm, torques, _ = ac.case("arm-b-2")
    ga = flexarm.simulate(arm, torques, 0.5, tolerance=1e-3, method="generalized_alpha", rho_inf=1.0)
    rk = flexarm.simulate(arm, torques, 0.5, tolerance=1e-3, method="rk4")
    assert ga.method == "generalized_alpha" and ga.max_error_estimate <= 1e-3
    true = ac.relative_errors(ac.signals(ga), ac.signals(rk))
    for name, e in true.items():
        assert e <= 1e-3 + rk.error_estimate[name]
    batch = flexarm.simulate_batch([arm, arm], torques, 0.5, tolerance=1e-3, threads=1, method="rk4")
    for b in batch:
        np.testing.assert_array_equal(b.q, rk.q)
        assert b.error_estimate == rk.error_estimate


def test_the_first_runs_on_two_threads_give_the_same_result():
    # The default (threads=0: two on a machine that has them) against one thread: the same runs in
    # the climb's order, so the same trajectory, estimate and steps to the bit; a Python callable
    # runs on one thread, and the batch of more than one worker keeps each case on its own.
    arm, torques, _ = ac.case("arm-b-6")
    one = flexarm.simulate(arm, torques, 0.3, tolerance=1e-4, threads=1)
    two = flexarm.simulate(arm, torques, 0.3, tolerance=1e-4, threads=2)
    default = flexarm.simulate(arm, torques, 0.3, tolerance=1e-4)
    assert one.method == "rk8" and len(one.metadata["run_steps"]) >= 3
    for other in (two, default):
        np.testing.assert_array_equal(other.q, one.q)
        np.testing.assert_array_equal(other.qd, one.qd)
        assert other.error_estimate == one.error_estimate
        assert other.metadata["run_steps"] == one.metadata["run_steps"]
    profiles = [flexarm.BangBang(0.1, 0.5, 1.0), flexarm.BangBang(0.05, 0.5, 1.0)]
    callable_ = flexarm.simulate(arm, lambda t, q, qd: [float(p(t)) for p in profiles], 0.3, tolerance=1e-4,
                                 threads=2)
    # a callable may have kinks no method can know: its estimate comes from a second triple
    # (docs/theory.md §11.1), so it runs the same first runs and at least one more
    steps = callable_.metadata["run_steps"]
    assert len(steps) >= 4 and steps[:3] == one.metadata["run_steps"][:3], steps
    k = round(callable_.metadata["output_dt"] / callable_.dt)
    same = flexarm.simulate(arm, torques, 0.3, callable_.dt, record_every=k, method="rk8")
    np.testing.assert_allclose(callable_.q, same.q, rtol=0, atol=1e-12)
    batch = flexarm.simulate_batch([arm, arm], torques, 0.3, tolerance=1e-4, threads=2)
    for b in batch:
        np.testing.assert_array_equal(b.q, one.q)
    # generalized-α too, now that no run depends on an earlier one's ranges (its Newton budget, gone)
    damped, _, _ = ac.case("arm-b-6-damped")
    ga = [flexarm.simulate(damped, torques, 0.3, tolerance=1e-3, threads=t, method="generalized_alpha", rho_inf=1.0)
          for t in (1, 2)]
    assert ga[0].method == "generalized_alpha" and len(ga[0].metadata["run_steps"]) >= 3
    np.testing.assert_array_equal(ga[1].q, ga[0].q)
    assert ga[1].error_estimate == ga[0].error_estimate
    assert ga[1].metadata["newton_iterations"] == ga[0].metadata["newton_iterations"]


@pytest.mark.parametrize("bad", [-1, 1.5, "two"])
def test_a_bad_threads_names_it(bad):
    arm, torques, _ = ac.case("arm-b-2")
    with pytest.raises(ValueError, match="threads"):
        flexarm.simulate(arm, torques, 0.1, tolerance=1e-3, threads=bad)


def test_generalized_alpha_sequence_is_not_stopped_by_its_newton_floor():
    # Steel preset, 0.3 s, generalized-α with rho_inf = 1 as the base: its finest runs take over
    # a million steps, and the default Newton stop (remaining increment below 1e-12 of |q|, the
    # hub angles, 4,000x the tip deflections) left 2.5e-3 of a tip deflection's range where the
    # truncation error is 4.9e-4, returned with an estimate of 6e-4 (docs/theory.md §11.1). The
    # tolerance mode now iterates such runs to round-off: the target is met and estimated.
    # (The end effector's x, 5e-8 off — 20,000x below the target — is estimated at 1.4e-8: below
    # 1e-6 an error of this method no longer converges at its order, and the lower bound is
    # checked from there up.)
    t_ref, ref, ref_err, meta = load_reference(DATA / "steel-two-link-0.3s.npz")
    arm, torques, t_end = ac.case(meta["name"], meta["t_end"])
    tr = flexarm.simulate(arm, torques, t_end, tolerance=TOL, method="generalized_alpha", rho_inf=1.0)
    assert tr.method == "generalized_alpha"
    true = ac.relative_errors(ac.signals(tr), ref)
    assert max(true.values()) >= 0.1 * TOL  # the worst signal is estimated, and sharply (below)
    for name, e in true.items():
        assert e <= TOL, f"{name}: true error {e:.3g} above the tolerance"
        if e >= 1e-3 * TOL:
            assert tr.error_estimate[name] >= e / 3 - ref_err[name], name
        if e >= max(10 * ref_err[name], 0.1 * TOL):
            assert tr.error_estimate[name] <= 3 * e, name


def test_newton_increment_tolerance_is_checked_and_reaches_the_run():
    o = flexarm.SimulationOptions()
    assert o.newton_increment_tolerance == 1e-12 and "newton_increment_tolerance" in o.fields()
    for bad in (-1e-12, 1.0, float("nan")):
        o.newton_increment_tolerance = bad
        with pytest.raises(ValueError, match="newton_increment_tolerance"):
            o.check()
    o.newton_increment_tolerance = 0.0
    o.check()


def test_track_tolerance_mode_meets_the_target_on_its_torques():
    arm = ac.arm_b(2)
    jt = flexarm.JointTrajectory.rest_to_rest([0.0, 0.0], [0.6, -0.4], 0.4)
    tr = flexarm.track(arm, jt, tolerance=1e-3)
    est = tr.metadata["error_estimate"]
    assert max(est.values()) <= 1e-3 and {"tau[0]", "tau[1]", "tip_deflection[0]"} <= set(est)
    # truth: a run at a quarter of the chosen step (RK4: its error is 1/256 of the chosen run's)
    k = round(tr.metadata["output_dt"] / tr.dt)
    fine = flexarm.track(arm, jt, tr.dt / 4, record_every=4 * k)
    for name, a, b in [("tau[0]", tr.tau[:, 0], fine.tau[:, 0]), ("tau[1]", tr.tau[:, 1], fine.tau[:, 1]),
                       ("tip_deflection[1]", tr.tip_deflections[:, 1], fine.tip_deflections[:, 1])]:
        e = np.max(np.abs(a - b)) / max(np.ptp(b), 1e-6)
        assert e <= 1e-3 and est[name] >= e / 3, name


def test_track_tolerance_mode_on_generalized_alpha_estimates_its_torques():
    # A soft arm under gravity tracked with generalized-α to 1e-5: the Newton stop against ‖q‖∞
    # gave the fine runs an error that grew as the step fell, so the climb's estimate (6.3e-6)
    # was ten times below the true error of tau[1] (6.4e-5). Truth: RK4 at a quarter of its
    # tolerance-mode step.
    link = flexarm.Link(0.5, 0.2, 20.0, modes=2)
    arm = flexarm.Arm([link, link], [flexarm.Hub(0.0, 0.1), flexarm.Hub(1.0, 0.1)], flexarm.Payload(0.1, 0.0005),
                      (0.0, -9.81))
    jt = flexarm.JointTrajectory.rest_to_rest([-0.3, 1.2], [0.9, 0.2], 1.5)
    tr = flexarm.track(arm, jt, tolerance=1e-5, method="generalized_alpha")
    est = tr.metadata["error_estimate"]
    rk = flexarm.track(arm, jt, tolerance=1e-7, method="rk4")
    for name, a, b in [("tau[0]", tr.tau[:, 0], rk.tau[:, 0]), ("tau[1]", tr.tau[:, 1], rk.tau[:, 1]),
                       ("tip_deflection[1]", tr.tip_deflections[:, 1], rk.tip_deflections[:, 1])]:
        e = np.max(np.abs(a - b)) / max(np.ptp(b), 1e-6)
        assert e <= 1e-5 and e / 3 <= est[name] <= 3 * e + 1e-7, (name, e, est[name])


@pytest.mark.parametrize("method", ["rk4", "rk8"])
def test_stability_monitor_stops_a_step_that_becomes_unstable(method):
    # The stable step checked before the run is that of the arm at rest (feedback gains included);
    # a hub spinning at 40 rad/s stiffens the links (geometric stiffening under centrifugal load),
    # which raises the highest frequency above what 0.9x the rest limit can integrate. The monitor
    # linearises at the current state and stops the run with the time and the limit. Without the
    # monitor the same run diverges (the state becomes non-finite).
    arm = ac.arm_b(2)
    assert arm.geometric_stiffening
    h = 0.9 * flexarm.stable_step(arm, method)
    qd0 = np.zeros(arm.dof)
    qd0[0] = 40.0
    with pytest.raises(ValueError, match=rf"{method} became unstable at t = 0 s.* needs dt <= [0-9.e-]+ s"):
        flexarm.simulate(arm, [0.0, 0.0], 1.0, h, qd0=qd0, method=method)
    with pytest.raises(ValueError, match="non-finite"):
        flexarm.simulate(arm, [0.0, 0.0], 1.0, h, qd0=qd0, monitor_interval=0, method=method)
    # a slow spin passes: the run is stable and the monitor silent
    qd0[0] = 2.0
    run = flexarm.simulate(arm, [0.0, 0.0], 1.0, h, qd0=qd0, method=method)
    assert np.all(np.isfinite(run.q)) and abs(run.q[-1, 0] - 2.0) <= 1e-6


def _callable_bang_bang(switch, end):
    def f(t, q, qd):
        return [0.1 if t < switch else (-0.1 if t < end else 0.0), 0.0]
    return f


def test_a_callable_declares_its_jumps_and_the_tolerance_mode_meets_the_target():
    # A callable's switches fall inside steps unless it declares them (docs/theory.md §11.1):
    # undeclared, the tolerance mode returned an estimate of 2.2e-5 for a true error of 2.1e-4 at
    # tolerance 1e-4. Declared as f.breakpoints, every run's steps end on them.
    link = flexarm.Link(0.5, 0.2, 1.0, modes=2)
    arm = flexarm.Arm([link, link], [flexarm.Hub(0.0, 0.1), flexarm.Hub(1.0, 0.1)], flexarm.Payload(0.1, 5e-4))
    switch, end = 0.05037, 0.10074
    profile = [flexarm.BangBang(0.1, switch, end), 0.0]
    ref = flexarm.simulate(arm, profile, 0.2, 1e-3, method="dopri5", rtol=1e-12, atol=1e-14)
    f = _callable_bang_bang(switch, end)
    f.breakpoints = [switch, end]
    # a fixed step: the same steps and stages as the profile's
    h = 0.5 * flexarm.stable_step(arm)
    a, b = flexarm.simulate(arm, f, 0.2, h), flexarm.simulate(arm, profile, 0.2, h)
    np.testing.assert_allclose(a.q, b.q, rtol=0, atol=1e-13 * np.max(np.abs(b.q)))
    truth = ac.signals(ref)
    for tol in (1e-3, 1e-4):
        tr = flexarm.simulate(arm, f, 0.2, tolerance=tol)
        for name, e in ac.relative_errors(ac.signals(tr), truth).items():
            assert e <= tol, (tol, name, e)
            assert tr.error_estimate[name] >= e / 3, (tol, name)
    for bad in ("soon", [[0.1, 0.2]], [float("nan")]):
        f.breakpoints = bad
        with pytest.raises(ValueError, match="breakpoints"):
            flexarm.simulate(arm, f, 0.2, h)


def test_stability_monitor_checks_a_short_run_and_names_the_limit_of_a_growing_mode():
    # Eight RK4 steps at 0.98 of the rest limit under 5 N m: the spinning link stiffens and the
    # run blows up without reaching inf (a tip deflection of 30 km, a hub rate of 2e7 rad/s). The
    # monitor, which looked only every 256 steps, returned it silently; it now checks a run
    # shorter than that every quarter of it and at its end.
    arm = flexarm.Arm([flexarm.Link(0.5, 0.2, 1.0, modes=1)], [flexarm.Hub(0.0, 0.01)])
    h = 0.98 * flexarm.stable_step(arm)
    assert round(0.5 / h) == 8
    with pytest.raises(ValueError, match=r"rk4 became unstable at t = 0\.\d+ s") as err:
        flexarm.simulate(arm, [flexarm.Constant(5.0)], 0.5, h)
    limit = float(re.search(r"needs dt <= ([0-9.e+-]+) s", str(err.value)).group(1))
    assert 0.5 * h < limit < h
    # an eigenvalue with a small positive real part (the spin-up's growing mode) sets its limit by
    # its imaginary part, as stable_step does; it gave "dt <= 4.5e-12 s" for 0.22 + 43.8i rad/s
    with pytest.raises(ValueError, match="became unstable") as err:
        flexarm.simulate(arm, [flexarm.Constant(2.0)], 0.5, h, monitor_interval=1)
    m = re.search(r"eigenvalue ([0-9.e+-]+) [+-] ([0-9.e+-]+)i rad/s.*needs dt <= ([0-9.e+-]+) s", str(err.value))
    re_part, im_part, limit = (float(g) for g in m.groups())
    assert re_part > 0.0 and 0.5 * 2.78 / im_part < limit <= 2.9 / im_part
    # the same arm at half the limit runs to the end, checked and unchanged
    a = flexarm.simulate(arm, [flexarm.Constant(5.0)], 0.5, 0.25 * h)
    b = flexarm.simulate(arm, [flexarm.Constant(5.0)], 0.5, 0.25 * h, monitor_interval=0)
    np.testing.assert_array_equal(a.q, b.q)


def test_stability_monitor_leaves_a_stable_run_unchanged():
    arm, torques, _ = ac.case("arm-b-2")
    h = 0.5 * flexarm.stable_step(arm, "rk4")
    a = flexarm.simulate(arm, torques, 0.5, h)
    b = flexarm.simulate(arm, torques, 0.5, h, monitor_interval=0)
    np.testing.assert_array_equal(a.q, b.q)


BENCH_DATA = ROOT / "bench" / "data"


@pytest.mark.parametrize("case", ["arm-b-12-damped-linear", "arm-b-12-damped", "arm-b-12-damped-exact"])
def test_a_damped_stiff_arm_gets_generalized_alpha_and_meets_the_target(case):
    # Arm B with 12 modes per link and 2 % modal damping: RK4's stable step is 1 ms/26, its
    # fast modes decay within milliseconds, so the default is generalized-α with ρ∞ = 1
    # (docs/theory.md §11.3); checked against the stored RK4-halving references of bench/data.
    t_ref, ref, ref_err, meta = load_reference(BENCH_DATA / f"{case}-3s.npz")
    arm, torques, t_end = ac.case(meta["name"], meta["t_end"])
    tr = flexarm.simulate(arm, torques, t_end)  # neither dt nor tolerance: 1e-3, method chosen
    assert tr.method == "generalized_alpha" and tr.metadata["rho_inf"] == 1.0
    np.testing.assert_allclose(tr.t, t_ref, rtol=0, atol=1e-12)
    for name, e in ac.relative_errors(ac.signals(tr), ref).items():
        assert e <= TOL, f"{name}: true error {e:.3g} above the tolerance"
        assert tr.error_estimate[name] >= e / 3 - ref_err[name], name
        if e >= max(10 * ref_err[name], 0.1 * TOL):
            assert tr.error_estimate[name] <= 3 * e, name


def test_a_triple_with_a_pre_asymptotic_run_gets_a_sharp_estimate():
    # Arm B, six modes, 3 s: RK4's error stays near 1 % from its stable step (k = 2 steps per ms)
    # down to k = 9, then falls as h^4 (docs/theory.md §11.1). The climb doubles k; the triple
    # (8, 16, 32) meets 1e-3 at an observed order near 2, its estimate (5.7e-4) is 3.7x the true
    # error, so a run between its two finest, k = sqrt(16 * 32) = 23, replaces the pre-asymptotic
    # coarsest and the triple (16, 23, 32) estimates the same finest run within the bounds below.
    t_ref, ref, ref_err, meta = load_reference(BENCH_DATA / "arm-b-6-3s.npz")
    arm, torques, t_end = ac.case(meta["name"], meta["t_end"])
    tr = flexarm.simulate(arm, torques, t_end, method="rk4")  # the default there is rk8
    steps = [round(1e-3 / h) for h in tr.metadata["run_steps"]]
    assert steps[:5] == [2, 4, 8, 16, 32] and steps[-1] not in (2, 4, 8, 16, 32), steps
    assert 16 < steps[-1] < 32 and tr.dt == pytest.approx(1e-3 / 32)
    for name, e in ac.relative_errors(ac.signals(tr), ref).items():
        assert e <= TOL, name
        assert tr.error_estimate[name] >= e / 3 - ref_err[name], name
        if e >= max(10 * ref_err[name], 0.1 * TOL):
            assert tr.error_estimate[name] <= 3 * e, (name, tr.error_estimate[name], e)


def test_fast_undamped_modes_get_rk8_and_a_resolved_arm_keeps_rk4():
    # Modes faster than the output grid whose phase matters (undamped, or too lightly damped
    # or too few for generalized-α) get rk8; an arm whose RK4 step reaches the output spacing
    # keeps rk4, whose 4 evaluations a step are then cheaper than rk8's 12.
    for name, method in (("arm-b-12", "rk8"), ("arm-b-6-damped", "rk8"), ("steel-two-link", "rk8"),
                         ("three-link-aluminium", "rk4"), ("arm-b-2", "rk4")):
        arm, torques, _ = ac.case(name)
        tr = flexarm.simulate(arm, torques, 0.1, tolerance=1e-3)  # output every 1 ms
        assert tr.method == method, name
        assert tr.metadata["total_evaluations"] == (12 if method == "rk8" else 4) * tr.metadata["total_steps"], name


def test_an_output_spacing_written_to_a_few_digits_is_the_one_that_divides_t_end():
    # 0.0333333 over 0.1 s is 1/30 (it gave 1/40, 25 % finer than asked); a spacing that no whole
    # number of intervals comes near is still made slightly smaller.
    arm = flexarm.Arm([flexarm.Link(0.5, 0.2, 1.0, modes=1)], [flexarm.Hub(0.0, 0.1)])
    tr = flexarm.simulate(arm, [0.1], 0.1, tolerance=1e-3, output_dt=0.0333333)
    np.testing.assert_allclose(np.diff(tr.t), 0.1 / 3, rtol=1e-12)
    tr = flexarm.simulate(arm, [0.1], 0.1, tolerance=1e-3, output_dt=0.03)
    np.testing.assert_allclose(np.diff(tr.t), 0.025, rtol=1e-12)


def test_the_tolerance_mode_controls_the_motor_angles_and_torsions_of_elastic_joints():
    # Every recorded signal: with elastic joints also q_m[i] and the torsion k (q_m − θ_i), which
    # the estimate left out (docs/theory.md §11.1, §21).
    m = flexarm.load_model("deluca-siciliano-elastic-joints")
    torques, t_end = m.make_torques(), 0.5
    tr = flexarm.simulate(m.arm, torques, t_end, tolerance=1e-3)
    ref = flexarm.simulate(m.arm, torques, t_end, tr.metadata["output_dt"], method="dopri5", rtol=1e-12,
                           atol=1e-14)
    np.testing.assert_allclose(tr.t, ref.t, rtol=0, atol=1e-12)
    est = tr.error_estimate
    for c, i in enumerate(m.arm.elastic_joints):
        for name, a, b, floor in ((f"q_m[{i}]", tr.motor_angles[:, c], ref.motor_angles[:, c], 1e-6),
                                  (f"torsion[{i}]", tr.joint_torsions[:, c], ref.joint_torsions[:, c], 1e-6)):
            e = np.max(np.abs(a - b)) / max(np.ptp(b), floor)
            assert name in est and e <= 1e-3 and est[name] >= e / 3, (name, e, est.get(name))


def _check_against_dopri(tr, arm, torques, t_end, tol, **ref_kw):
    """tr (a tolerance-mode run) against DOPRI5 at rtol 1e-12 on its output times, with the
    reference's own error its difference to rtol 1e-11: the promise of §11.1 per signal."""
    H = tr.metadata["output_dt"]
    refs = [flexarm.simulate(arm, torques, t_end, H, method="dopri5", rtol=r, atol=r * 1e-2, **ref_kw)
            for r in (1e-12, 1e-11)]
    ref, loose = (ac.signals(r) for r in refs)
    own = ac.relative_errors(loose, ref)
    for name, e in ac.relative_errors(ac.signals(tr), ref).items():
        est = tr.error_estimate[name]
        assert e <= tol, (name, e, est)
        assert est >= e / 3 - own[name], (name, e, est)
        if e >= max(10 * own[name], 0.1 * tol):
            assert est <= 3 * e, (name, e, est)


@pytest.mark.parametrize("geometry", ["linear", "exact"])
def test_rk4_whose_first_runs_lose_the_fastest_mode_s_phase_takes_a_second_triple(geometry):
    # Two links with EI 200 and two modes: RK4's stable step (1.0017 ms) is just above the 1 ms
    # output spacing, so the default is RK4, and its runs at 1, 2 and 4 steps per ms all lose the
    # second mode's phase (its frequency error (ωh)⁴/120 accumulates to radians over the second);
    # their differences happened to fall at the order's ratio, and tip_deflection[1] was
    # returned 2.3e-3 off with an estimate of 1.8e-4. Such a climb now takes a second triple.
    link = flexarm.Link(0.5, 0.2, 200.0, modes=2)
    arm = flexarm.Arm([link, link], [flexarm.Hub(0.0, 0.01), flexarm.Hub(0.1, 0.01)], flexarm.Payload(0.05, 1e-5),
                      geometry=geometry)
    torques = [flexarm.Constant(0.2), flexarm.Constant(0.03)]
    tr = flexarm.simulate(arm, torques, 1.0)
    assert tr.method == "rk4" and len(tr.metadata["run_steps"]) >= 4
    _check_against_dopri(tr, arm, torques, 1.0, TOL)


@pytest.mark.parametrize("callable_", [False, True])
def test_clipped_torques_take_a_second_triple(callable_):
    # A saturated PD: kinks at times that depend on the state, which no step can follow, so the
    # error falls erratically with the step (4.7e-3, 4.0e-4, 1.0e-4, 3.7e-5 at 1, 2, 4, 8 steps
    # per ms) and the triple (1, 2, 4) looked asymptotic: tau[1] returned 1.04e-4 off at a
    # tolerance of 1e-4, its estimate 2.2e-5. Clipped torques and Python callables (which may
    # saturate) take a second triple.
    arm = ac.arm_b(2).with_torque_limits([0.05, 0.02])
    pd = [flexarm.JointPD(5.0, 0.5, target=1.0), flexarm.JointPD(2.0, 0.2, target=-0.5)]
    if callable_:
        def torques(t, q, qd):
            return np.clip([5.0 * (1.0 - q[0]) - 0.5 * qd[0], 2.0 * (-0.5 - q[1]) - 0.2 * qd[1]],
                           [-0.05, -0.02], [0.05, 0.02])
        tr = flexarm.simulate(arm, torques, 2.0, tolerance=1e-4)
    else:
        tr = flexarm.simulate(arm, pd, 2.0, tolerance=1e-4, clip_torques=True)
    assert len(tr.metadata["run_steps"]) >= 4
    _check_against_dopri(tr, arm, pd, 2.0, 1e-4, clip_torques=True)


def test_a_stiff_callable_whose_first_runs_diverge_is_run_again_at_finer_steps():
    # A Python callable PD (kp 100 / 50, kd 10 / 5): its gains are invisible to the stability
    # check, so RK4's first runs at the open-loop limit diverge. The callable then saw a
    # non-finite state and the call stopped blaming it ("returned a non-finite torque"); a state
    # that is not finite is now the run's divergence, repeated at 1.5 k like any other.
    arm = ac.arm_b(2)
    pd = [flexarm.JointPD(100.0, 10.0, target=0.5), flexarm.JointPD(50.0, 5.0, target=-0.2)]

    def torques(t, q, qd):
        return np.array([100.0 * (0.5 - q[0]) - 10.0 * qd[0], 50.0 * (-0.2 - q[1]) - 5.0 * qd[1]])

    tr = flexarm.simulate(arm, torques, 1.0, tolerance=1e-3)
    assert tr.metadata["run_steps"][0] < 1e-3 / 1.5  # the first runs failed and were repeated
    _check_against_dopri(tr, arm, pd, 1.0, TOL)
    with pytest.raises(ValueError, match=r"at t = .* the integration diverged"):
        flexarm.simulate(arm, torques, 1.0, 1e-3, method="rk4", check_stability=False)


def test_a_joint_damper_too_weak_to_damp_the_joint_mode_keeps_the_explicit_base():
    # Elastic joints of k = 1e5 N m/rad on a rotor of J_m r² = 1e-4 kg m²: a joint mode near
    # 31,600 rad/s that a 1 ms output grid does not resolve. A damper of 1e-9 N m s/rad (a damping
    # ratio of 1e-7) used to count as damped and choose generalized-α, which then followed the
    # undamped mode with 27,007 steps per ms (63 s where RK8 takes about 1 s); a damping ratio of
    # at least 1 % (d >= 0.02 √(k J_m r²) = 0.063) chooses it.
    link = flexarm.Link(0.5, 0.2, 1000.0, modes=4, damping_ratio=0.0101)

    def arm(d):
        hubs = [flexarm.Hub(0.0, 0.01, joint=flexarm.ElasticJoint(1e5, 1e-6, gear_ratio=10.0, damping=d)),
                flexarm.Hub(0.1, 0.01, joint=flexarm.ElasticJoint(1e5, 1e-6, gear_ratio=10.0, damping=d))]
        return flexarm.Arm([link, link], hubs, flexarm.Payload(0.05, 1e-5))

    torques = [flexarm.BangBang(1.0, 0.2, 0.4), flexarm.BangBang(0.5, 0.2, 0.4)]
    weak = flexarm.simulate(arm(1e-9), torques, 0.05, tolerance=1e-3)
    assert weak.method == "rk8"
    strong = flexarm.simulate(arm(0.07), torques, 0.05, tolerance=1e-3)
    assert strong.method == "generalized_alpha"


def test_sampled_torques_with_an_output_dt_that_does_not_divide_t_end_are_refused():
    # The tolerance mode's output times are j·H with H = t_end/334 for output_dt = 3 ms over 1 s;
    # an array built on flexarm.output_times(1.0, 0.003) (a last, shorter interval) has the same
    # number of rows and was read at those times, 3.3e-3 of its range off, silently.
    arm = ac.arm_b(2)
    t = flexarm.output_times(1.0, 0.003)
    with pytest.raises(ValueError, match=r"output_dt = 0\.003 is invalid with sampled torques.*t_end/334"):
        flexarm.simulate(arm, np.column_stack([0.1 * np.sin(t), 0.05 * np.cos(t)]), 1.0, tolerance=1e-3,
                         output_dt=0.003)
    H = flexarm._core.output_spacing(1.0, 0.003)
    t = flexarm.output_times(1.0, H)
    tr = flexarm.simulate(arm, np.column_stack([0.1 * np.sin(t), 0.05 * np.cos(t)]), 1.0, tolerance=1e-3, output_dt=H)
    np.testing.assert_allclose(tr.t, t, rtol=0, atol=1e-12)
    np.testing.assert_allclose(tr.tau[:, 0], 0.1 * np.sin(t), rtol=0, atol=1e-12)


def test_exprb32_whose_first_run_is_far_off_takes_a_second_triple():
    # A stiff, damped arm (EI 1000, three modes, 2 %) on exprb32: the run at one step per ms is in
    # another regime than the finer ones (tip deflection errors 2.3e-4, 1.6e-5, 1.0e-5 at 1, 2, 4
    # steps per ms: D_1/D_2 three times the order-3 ratio), and the triple returned the tip
    # 1.0e-5 off at a tolerance of 5e-6, its estimate 1.3e-6. Such a triple now takes a second one.
    link = flexarm.Link(0.5, 0.2, 1000.0, modes=3, damping_ratio=0.02)
    arm = flexarm.Arm([link, link], [flexarm.Hub(0.0, 0.01), flexarm.Hub(0.1, 0.01)], flexarm.Payload(0.05, 1e-5))
    torques = [flexarm.BangBang(1.0, 0.2, 0.4), flexarm.BangBang(0.5, 0.2, 0.4)]
    tr = flexarm.simulate(arm, torques, 0.5, tolerance=5e-6, method="exponential_rosenbrock")
    assert len(tr.metadata["run_steps"]) > 3
    _check_against_dopri(tr, arm, torques, 0.5, 5e-6)
