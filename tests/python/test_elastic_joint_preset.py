"""The elastic-joint De Luca–Siciliano preset (docs/theory.md §21.6): its values,
the resonances of a bang-bang response against the linearised arm, and a ZVD
shaper under motor-side joint PD against the unshaped step.

Truth: the joint-spring formula for the values; the natural frequencies of the
linearisation (computed without the simulation) for the spectra; the unshaped
run of the same closed loop for the shaper."""

from __future__ import annotations

import math

import numpy as np
import pytest

import flexarm
from flexarm import analysis as an

PRESET = "deluca-siciliano-elastic-joints"


def _rigid_straight_inertia(arm):
    """Rotary inertia [kg m²] about the base of the straight arm, every link rigid:
    hub 1, the rods (ρl³/3 and the parallel axis), hub 2's mass at l_1 and its
    inertia, the payload at l_1 + l_2 with its inertia (written out by hand)."""
    (a, b), (h0, h1), p = arm.links, arm.hubs, arm.payload
    l1, l2 = a.length, b.length
    rods = a.mass_per_length * l1**3 / 3 + b.mass_per_length * ((l1 + l2) ** 3 - l1**3) / 3
    return h0.inertia + rods + h1.mass * l1**2 + h1.inertia + p.mass * (l1 + l2) ** 2 + p.inertia


def test_preset_values_and_joint_one_spring_near_one_hertz():
    model = flexarm.load_model(PRESET)
    arm = model.arm
    assert arm.elastic_joints == [0, 1] and arm.dof == 2 + 4 + 2
    j0, j1 = arm.hubs[0].joint, arm.hubs[1].joint
    assert (j0.stiffness, j0.rotor_inertia, j0.gear_ratio, j0.damping, j0.motor_friction) == (24.4, 1e-5, 100.0, 0, 0)
    assert (j1.stiffness, j1.rotor_inertia, j1.gear_ratio, j1.damping, j1.motor_friction) == (47.5, 2e-5, 50.0, 0, 0)
    # the links, hubs and payload are those of deluca-siciliano-1991
    rigid = flexarm.load_model("deluca-siciliano-1991").arm
    for a, b in zip(arm.links, rigid.links):
        assert (a.length, a.mass_per_length, a.flexural_rigidity, a.modes) == (
            b.length, b.mass_per_length, b.flexural_rigidity, b.modes)
    assert [(h.mass, h.inertia, h.torque_limit) for h in arm.hubs] == [
        (h.mass, h.inertia, h.torque_limit) for h in rigid.hubs]
    # the paper's joint 1 (the base, hubs[0]): its spring alone, the arm beyond it
    # rigid and straight, motor held
    J = _rigid_straight_inertia(arm)
    f_spring = math.sqrt(j0.stiffness / J) / (2 * math.pi)
    assert f_spring == pytest.approx(1.0, abs=0.005)
    # between link 1's modes 0.48 and 1.80 Hz (today's rigid-joint arm, the published values)
    f_link1 = rigid.modes(0).frequency_hz
    assert np.round(f_link1, 2).tolist() == [0.48, 1.80]
    assert f_link1[0] < f_spring < f_link1[1]
    # the same through the model: both links rigid, joint 2 rigid (held), motor 1 held
    rigid_links = [flexarm.Link(l.length, l.mass_per_length, 1.0, modes=0) for l in arm.links]
    one = flexarm.Arm(rigid_links, [arm.hubs[0], flexarm.Hub(arm.hubs[1].mass, arm.hubs[1].inertia)], arm.payload)
    assert one.natural_frequencies(joints="locked")[0] == pytest.approx(f_spring, rel=1e-9)
    # joint 2: rigid link 2 with hub 2 and the payload on its spring, 3.00 Hz (between 2.18 and 15.91 Hz)
    b, p = arm.links[1], arm.payload
    J2 = arm.hubs[1].inertia + b.mass_per_length * b.length**3 / 3 + p.mass * b.length**2 + p.inertia
    assert math.sqrt(j1.stiffness / J2) / (2 * math.pi) == pytest.approx(3.0, abs=0.005)


def _torsions(arm, tr):
    """k (q_m − θ) of every elastic joint, (K, n_elastic) [N m]."""
    return np.column_stack([arm.hubs[i].joint.stiffness * (tr.q[:, arm.motor_index(i)] - tr.q[:, i])
                            for i in arm.elastic_joints])


@pytest.fixture(scope="module")
def bang_bang():
    """The preset's bang-bang at 1/100 of its motor torques (0.001 and 0.0002 N m):
    small motions about the straight arm, so that the spectrum holds the linear
    modes and not their nonlinear combinations (at full amplitude the sum tone f2 + f4
    stood out 5e-8 below the largest peak of tip[0]; measured with an earlier joint-1
    stiffness of 20.4 N m/rad). RK4, 1 ms, 20 s: resolution 0.05 Hz."""
    from flexarm.model_file import make_torques

    model = flexarm.load_model(PRESET)
    small = [dict(t, amplitude=0.01 * t["amplitude"]) for t in model.torques]
    return model.arm, flexarm.simulate(model.arm, make_torques(small, PRESET), 20.0, 1e-3, method="rk4")


def test_bang_bang_peaks_are_the_free_frequencies(bang_bang):
    arm, run = bang_bang
    free = np.asarray(arm.natural_frequencies(run.q[-1], "free"))
    assert free.size == 4 + 2
    # the configuration hardly moved from the straight arm's (joint 2 within 1e-3 rad)
    np.testing.assert_allclose(free, arm.natural_frequencies(None, "free"), rtol=1e-4)
    found = set()
    for name in ("tip[0]", "tip[1]"):
        res = an.resonance_table(run, arm, name)
        peaks = res["peaks"]
        assert len(peaks) >= 3, peaks
        # every peak is a free frequency, to the spectral resolution (two bins of 0.05 Hz;
        # measured |Δf| <= 6e-4 Hz)
        assert all(m.startswith("free ") for m in peaks["predicted mode"]), peaks
        np.testing.assert_array_less(np.abs(peaks["Δf [Hz]"]), res["tolerance"] + 1e-12)
        found |= set(peaks["predicted mode"])
    # the joint torsions, by the same spectrum, peak rule and tolerance
    tors = _torsions(arm, run)
    for k in range(tors.shape[1]):
        f, p = an.power_spectral_density(tors[:, k] - tors[:, k].mean(), run.t)
        peaks = an.match_peaks(an.find_resonance_peaks(f, p), {"free": free}, res["tolerance"])
        assert len(peaks) >= 2 and all(m.startswith("free ") for m in peaks["predicted mode"]), peaks
        found |= set(peaks["predicted mode"])
    # the four lowest free modes are all seen (16.1 and 77.7 Hz stay below the peak rule)
    assert {"free 1", "free 2", "free 3", "free 4"} <= found, found


def test_zvd_shaper_under_motor_side_pd_cuts_the_residual_vibration_100_times():
    """Move (0.5, −0.3) rad under a joint PD on each motor (kp = 4, 1.5 N m/rad,
    kd = 1, 0.3 N m s/rad), step reference against the ZVD-shaped step. The
    shaper is designed on the closed loop's lightly damped modes at the target
    (control.design_shaper: 0.26, 2.55, 2.66, 3.56, 16.1 and 77.7 Hz; the modes
    at 0.52 and 1.14 Hz have ζ ≈ 0.5 and decay by themselves). Residual: the
    largest |value| over 15–20 s of each tip deflection and each joint torsion
    k (q_m − θ). Measured ratios 330 (tip 0), 1857 (tip 1), 371 and 496 (torsions)."""
    arm = flexarm.load_model(PRESET).arm
    move, kp, kd = np.array([0.5, -0.3]), [4.0, 1.5], [1.0, 0.3]
    controllers = [flexarm.JointPD(kp[i], kd[i]) for i in range(2)]
    # the PD measures the motor angle: the closed loop of design_shaper acts on q_m
    K = flexarm.control.joint_pd_gain(arm, controllers)
    assert K[0, arm.motor_index(0)] == 4.0 and K[1, arm.dof + arm.motor_index(1)] == 0.3 and K[0, 0] == 0.0
    modes = flexarm.control.vibration_modes(arm, controllers, q=move)
    assert np.all(modes["damping_ratio"] > 0.0)  # the closed loop is stable
    shaper = flexarm.control.design_shaper(arm, "zvd", controllers, q=move)
    assert shaper.duration < 6.0  # done well before the residual window

    def residual(shaped):
        targets = [shaper.shape(flexarm.Step(move[i])) if shaped else flexarm.Step(move[i]) for i in range(2)]
        tr = flexarm.simulate(arm, [flexarm.JointPD(kp[i], kd[i], target=targets[i]) for i in range(2)], 20.0, 1e-3,
                              method="rk4")
        late = tr.t >= 15.0
        np.testing.assert_allclose(tr.q[-1, :2], move, atol=2e-3)  # the move is made
        return np.concatenate([np.abs(tr.tip_deflections[late]).max(axis=0),
                               np.abs(_torsions(arm, tr)[late]).max(axis=0)])

    step, shaped = residual(False), residual(True)
    assert np.all(step > 1e-4), step  # the unshaped step leaves vibration worth cutting
    ratio = step / shaped
    assert np.all(ratio >= 100.0), ratio
