"""flexarm.sweep: parameter addressing, metrics against independent computations
on the same runs, local thread pool vs a dask.distributed LocalCluster, failed
cases in their rows, checkpoints and resume, and the documented example."""

from __future__ import annotations

import importlib.util
import math
import os
import sys
from pathlib import Path

import numpy as np
import pandas as pd
import pytest

import flexarm as fa
from flexarm.sweep import expand_variations, read_checkpoint, sweep

ROOT = Path(__file__).resolve().parents[2]
PRESET = "deluca-siciliano-1991"


def one_link_arm(payload=0.1, modes=2):
    return fa.Arm([fa.Link(0.5, 0.2, 1.0, modes=modes)], [fa.Hub(0.0, 0.1)], fa.Payload(payload, 0.0005))


def bang(amplitude=0.1):
    return [fa.BangBang(amplitude, 0.25, 0.5)]


class Counter:
    """A metric that counts the runs it is called on (the local backend runs in-process)."""

    __name__ = "runs"

    def __init__(self, interrupt_at=None):
        self.calls = 0
        self.interrupt_at = interrupt_at

    def __call__(self, run):
        self.calls += 1
        if self.interrupt_at is not None and self.calls == self.interrupt_at:
            raise KeyboardInterrupt
        return float(len(run.t))


# --- variants and addressing -------------------------------------------------


def test_grid_is_the_cartesian_product_last_key_fastest():
    v = expand_variations({"payload.mass": [0.0, 0.1], "modes": np.array([1, 2, 3])})
    assert v == [{"payload.mass": 0.0, "modes": 1}, {"payload.mass": 0.0, "modes": 2},
                 {"payload.mass": 0.0, "modes": 3}, {"payload.mass": 0.1, "modes": 1},
                 {"payload.mass": 0.1, "modes": 2}, {"payload.mass": 0.1, "modes": 3}]
    assert all(type(x["modes"]) is int for x in v)
    explicit = [{"payload.mass": 0.2}, {"links[0].modes": 1}]
    assert expand_variations(explicit) == explicit
    assert expand_variations(pd.DataFrame({"dt": [1e-3, 2e-3]})) == [{"dt": 1e-3}, {"dt": 2e-3}]
    assert expand_variations(None) == [{}]


def test_addressed_fields_build_the_same_arms_as_direct_construction():
    variants = [{"links[1].flexural_rigidity": 2.5, "hubs[1].mass": 0.5},
                {"modes": 3, "payload.mass": 0.3},
                {"links[0].modes": 1, "links[0].length": 0.6, "payload.inertia": 0.002}]
    table = sweep(PRESET, variants, metrics=["locked_frequencies", "free_frequencies"], progress=False)
    assert table["error"].isna().all()

    def arm(ei1=1.0, mh1=1.0, modes=(2, 2), l0=0.5, mp=0.1, jp=0.0005):
        links = [fa.Link(l0, 0.2, 1.0, modes=modes[0]), fa.Link(0.5, 0.2, ei1, modes=modes[1])]
        return fa.Arm(links, [fa.Hub(0.0, 0.1), fa.Hub(mh1, 0.1)], fa.Payload(mp, jp))

    direct = [arm(ei1=2.5, mh1=0.5), arm(modes=(3, 3), mp=0.3), arm(modes=(1, 2), l0=0.6, jp=0.002)]
    for k, a in enumerate(direct):
        for joints in ("locked", "free"):
            f = a.natural_frequencies(joints=joints)
            got = table.loc[k, [f"{joints}_frequencies[{j}]" for j in range(len(f))]].to_numpy(float)
            np.testing.assert_array_equal(got, f)
    # fewer frequencies than the widest variant: NaN padding
    assert math.isnan(table.loc[2, "free_frequencies[5]"]) and not math.isnan(table.loc[1, "free_frequencies[5]"])


@pytest.mark.parametrize("key, text", [
    ("payload.mas", "payload has no field 'mas'"),
    ("links[5].length", "links has 2 entries"),
    ("links[0].stiffness", "links[0] has no field 'stiffness'"),
    ("torques[0].amplitud", "torques[0] has no field 'amplitud'"),
    ("hubs.mass", "hubs is a list"),
    ("gravity[2]", "gravity has 2 entries"),
    ("links[0].section.width", "no 'section'"),
    ("payload..mass", "cannot read"),
])
def test_addressing_errors_name_the_key(key, text):
    with pytest.raises(ValueError, match=r"variations key '" + key.replace("[", r"\[").replace("]", r"\]")
                       .replace(".", r"\.") + "'.*" + text.replace("[", r"\[").replace("]", r"\]")):
        sweep(PRESET, {key: [1.0]}, t_end=0.1, progress=False)


def test_bad_arguments_raise_value_errors_naming_them():
    with pytest.raises(ValueError, match="'peak_deflection' is not a metric"):
        sweep(PRESET, {"payload.mass": [0.1]}, metrics=["peak_deflection"], progress=False)
    with pytest.raises(ValueError, match=r"'peak_torque\[3\]'.*2 links"):
        sweep(PRESET, {"payload.mass": [0.1]}, metrics=["peak_torque[3]"], progress=False)
    with pytest.raises(ValueError, match="torques is missing"):
        sweep(one_link_arm(), {"payload.mass": [0.1]}, t_end=0.1, dt=1e-3, progress=False)
    with pytest.raises(ValueError, match="t_end is missing"):
        sweep(one_link_arm(), {"payload.mass": [0.1]}, torques=bang(), dt=1e-3, progress=False)
    varied = sweep(one_link_arm(), {"t_end": [0.1, 0.2]}, torques=bang(), dt=1e-3, metrics=["peak_torque"],
                   progress=False)  # settings may come from the variations
    assert varied["error"].isna().all()
    with pytest.raises(ValueError, match="callable"):
        sweep(one_link_arm(), None, torques=lambda t, q, qd: [0.0], t_end=0.1, dt=1e-3, progress=False)
    with pytest.raises(ValueError, match="no usable name"):
        sweep(one_link_arm(), None, torques=bang(), t_end=0.1, dt=1e-3, metrics=[lambda r: 0.0], progress=False)
    with pytest.raises(ValueError, match=r"variations\['payload.mass'\]"):
        sweep(one_link_arm(), {"payload.mass": 0.1}, torques=bang(), t_end=0.1, dt=1e-3, progress=False)
    with pytest.raises(ValueError, match="checkpoint"):
        sweep(one_link_arm(), None, torques=bang(), t_end=0.1, dt=1e-3, checkpoint="x.csv", progress=False)


def test_varying_the_tolerance_replaces_the_models_step_by_either_name():
    # "tolerance" is "simulation.tolerance": varying it over a base with a dt failed every case
    doc = one_link_arm().to_dict()
    doc["simulation"] = {"dt": 1e-3, "t_end": 0.2}
    tables = [sweep(doc, {key: [1e-3, 1e-4]}, torques=bang(), metrics=["final_hub_angle"], progress=False)
              for key in ("simulation.tolerance", "tolerance")]
    for t in tables:
        assert t["error"].isna().all(), t["error"].tolist()
    np.testing.assert_array_equal(tables[0]["final_hub_angle"], tables[1]["final_hub_angle"])


def test_tolerance_replaces_the_models_step_and_record_every():
    # a [simulation] with dt and record_every: a tolerance (given or varied) failed every case on the
    # record_every the step had left behind; the CLI's --tolerance drops both
    doc = one_link_arm().to_dict()
    doc["simulation"] = {"dt": 1e-3, "record_every": 5, "t_end": 0.5}
    given = sweep(doc, {"payload.mass": [0.1, 0.2]}, torques=bang(), tolerance=1e-3, trajectories=True,
                  metrics=["final_hub_angle"], progress=False)
    varied = sweep(doc, {"tolerance": [1e-3, 1e-4]}, torques=bang(), trajectories=True,
                   metrics=["final_hub_angle"], progress=False)
    for t in (given, varied):
        assert t["error"].isna().all(), t["error"].tolist()
    for k, m in enumerate([0.1, 0.2]):
        direct = fa.simulate(one_link_arm(payload=m), bang(), 0.5, tolerance=1e-3)
        np.testing.assert_array_equal(given["trajectory"][k].t, direct.t)
        np.testing.assert_array_equal(given["trajectory"][k].q, direct.q)
    for k, tol in enumerate([1e-3, 1e-4]):
        direct = fa.simulate(one_link_arm(), bang(), 0.5, tolerance=tol)
        np.testing.assert_array_equal(varied["trajectory"][k].q, direct.q)
    # a dt given keeps the model's record_every (the thinning of that step)
    fixed = sweep(doc, None, torques=bang(), dt=5e-4, trajectories=True, metrics=["final_hub_angle"], progress=False)
    np.testing.assert_array_equal(fixed["trajectory"][0].q,
                                  fa.simulate(one_link_arm(), bang(), 0.5, 5e-4, record_every=5).q)


# --- torque inputs -------------------------------------------------------------


def _runs(table):
    assert table["error"].isna().all(), table["error"].tolist()
    return list(table["trajectory"])


def test_zero_order_hold_tables_stay_held():
    # Table(hold=True) was written without `hold`: a sweep ran it as linear interpolation
    arm = fa.load_model(PRESET).arm
    held = fa.Table([0.0, 0.5, 1.0, 1.5], [0.1, -0.1, 0.05, 0.0], hold=True)
    cases = [[held, 0.0], [fa.JointPD(2.0, 0.5, 0.1, feedforward=fa.Table([0.0, 1.0], [0.1, 0.0], hold=True)), 0.0]]
    for torques in cases:
        (run,) = _runs(sweep(arm, None, torques=torques, t_end=2.0, dt=1e-3, trajectories=True,
                             metrics=["final_hub_angle"], progress=False))
        np.testing.assert_array_equal(run.q, fa.simulate(arm, torques, 2.0, dt=1e-3).q)
    # the held profile differs from its linear interpolation: the check above can tell them apart
    linear = fa.simulate(arm, [fa.Table(held.times, held.values), 0.0], 2.0, dt=1e-3)
    assert abs(linear.q[-1, 0] - fa.simulate(arm, cases[0], 2.0, dt=1e-3).q[-1, 0]) > 1e-2


def test_joint_pd_targets_and_shaped_profiles_run_as_in_simulate():
    # a JointPD with a profile or JointTrajectory target failed in json; a Shaped profile was refused
    # as "a Python callable"
    arm = fa.load_model(PRESET).arm
    shaper = fa.InputShaper("zvd", 2.0, 0.05)
    motion = fa.JointTrajectory.rest_to_rest([0.0, 0.0], [0.5, 0.2], 1.0)
    cases = [
        [fa.JointPD(2.0, 0.5, fa.Step(0.3, 0.1)), 0.0],
        [fa.JointPD(2.0, 0.5, motion, joint=0), fa.JointPD(1.0, 0.2, motion)],
        [fa.JointPD(2.0, 0.5, shaper.shape(fa.Step(0.3)), feedforward=shaper.shape(fa.Sine(0.01, 1.0))), 0.0],
        [shaper.shape(fa.BangBang(0.1, 0.25, 0.5)), shaper.shape(shaper.shape(0.02))],
        [fa.JointPD(2.0, 0.5, shaper.shape(motion)), 0.0],
    ]
    for torques in cases:
        table = sweep(arm, {"payload.mass": [0.1, 0.3]}, torques=torques, t_end=1.5, dt=1e-3, trajectories=True,
                      metrics=["residual_vibration"], progress=False)
        for run, m in zip(_runs(table), [0.1, 0.3]):
            direct = fa.simulate(fa.Arm(arm.links, arm.hubs, fa.Payload(m, arm.payload.inertia)), torques, 1.5,
                                 dt=1e-3)
            np.testing.assert_array_equal(run.q, direct.q)
    # the target's parameters are addressable like the torque's own
    table = sweep(arm, {"torques[0].target.amplitude": [0.1, 0.4]}, torques=cases[0], t_end=1.0, dt=1e-3,
                  metrics=["final_hub_angle"], progress=False)
    assert table["error"].isna().all()
    assert table.loc[1, "final_hub_angle"] == fa.simulate(arm, [fa.JointPD(2.0, 0.5, fa.Step(0.4, 0.1)), 0.0],
                                                          1.0, dt=1e-3).q[-1, 0]


def test_bad_shaped_and_joint_pd_tables_name_the_key():
    table = sweep(one_link_arm(), [{"torques[0].amplitudes": [0.5, 0.6]}, {"torques[0].base.type": "joint-pd"}],
                  torques=[fa.InputShaper("zv", 2.0).shape(fa.Step(0.1))], t_end=0.2, dt=1e-3,
                  metrics=["peak_torque"], progress=False)
    assert "torques[0]: shaped:" in table.loc[0, "error"] and "summing to 1" in table.loc[0, "error"]
    assert "torques[0].base.type" in table.loc[1, "error"] and "one of constant" in table.loc[1, "error"]
    pd_table = sweep(one_link_arm(), {"payload.mass": [0.1]}, t_end=0.2, dt=1e-3, metrics=["peak_torque"],
                     torques=[{"type": "joint-pd", "kp": 1.0, "target": {"type": "ramp"}}], progress=False)
    assert "torques[0].target.type" in pd_table.loc[0, "error"] and "rest-to-rest" in pd_table.loc[0, "error"]


@pytest.mark.parametrize("output_dt", [None, 2e-3])
def test_sampled_torques_in_the_tolerance_mode_are_at_its_output_times(output_dt):
    # the tolerance mode has no dt: arrays at its output times (which simulate accepts) were refused
    arm = one_link_arm()
    t = fa.output_times(1.0, fa._core.output_spacing(1.0, output_dt or 0.0))
    u = [0.05 * np.sin(2 * np.pi * t)]
    kw = {} if output_dt is None else {"output_dt": output_dt}
    for torques in (u, np.column_stack(u)):
        (run,) = _runs(sweep(arm, None, torques=torques, t_end=1.0, trajectories=True, metrics=["peak_torque"],
                             progress=False, **kw))
        direct = fa.simulate(arm, u, 1.0, **kw)
        np.testing.assert_array_equal(run.t, direct.t)
        np.testing.assert_array_equal(run.q, direct.q)
    with pytest.raises(ValueError, match=rf"torques\[0\] has {len(t) - 1} samples.*one sample per output time "
                                         rf"\({len(t)} here: the tolerance mode's output times"):
        sweep(arm, None, torques=[u[0][:-1]], t_end=1.0, progress=False, **kw)
    with pytest.raises(ValueError, match=r"torques\[0\] is an array of torques.*give t_end="):
        sweep(arm, None, torques=u, progress=False)


# --- metrics -----------------------------------------------------------------


def test_metrics_equal_independent_reductions_of_the_same_simulation():
    arm = one_link_arm(payload=0.2)
    torques = [fa.BangBang(0.1, 0.5, 1.0)]
    t_end, dt = 2.0, 1e-3
    table = sweep(arm, [{}], torques=torques, t_end=t_end, dt=dt, trajectories=True, settling_tolerance=2e-3,
                  metrics=["peak_tip_deflection", "peak_tip_deflection[0]", "residual_vibration", "settling_time",
                           "peak_torque", "final_hub_angle", "dominant_frequency"], progress=False)
    run = fa.simulate(arm, torques, t_end, dt)
    w = np.abs(run.tip_deflections[:, 0])
    row = table.iloc[0]
    assert row["error"] is None
    np.testing.assert_array_equal(table["trajectory"][0].tip_deflections, run.tip_deflections)
    assert row["peak_tip_deflection"] == w.max() == row["peak_tip_deflection[0]"]
    assert row["peak_torque"] == np.abs(run.tau).max() == 0.1
    assert row["final_hub_angle"] == run.q[-1, 0]
    after = run.t >= 1.0 - 1e-12
    assert row["residual_vibration"] == w[after].max()
    # settling: brute force over the samples after the input, tolerance 2 mm
    t_after, w_after = run.t[after], w[after]
    settled = [k for k in range(len(t_after)) if np.all(w_after[k:] <= 2e-3)]
    expected = t_after[settled[0]] - 1.0 if settled else math.nan
    assert (math.isnan(row["settling_time"]) and math.isnan(expected)) or row["settling_time"] == expected


def test_settling_time_with_damping_and_nan_without():
    arm = fa.Arm([fa.Link(0.5, 0.2, 1.0, modes=2, damping_ratio=0.2)], [fa.Hub(0.0, 0.1)], fa.Payload(0.1, 0.0005))
    torques = [fa.BangBang(0.1, 0.25, 0.5)]
    table = sweep(arm, {"links[0].damping_ratio": [0.0, 0.2]}, torques=torques, t_end=4.0, dt=1e-3,
                  metrics=["settling_time", "peak_tip_deflection"], progress=False)
    assert math.isnan(table.loc[0, "settling_time"])  # undamped: never settles
    damped = fa.simulate(arm, torques, 4.0, 1e-3)
    w = np.abs(damped.tip_deflections[:, 0])
    tol = 0.02 * w.max()
    last_over = np.nonzero((damped.t >= 0.5 - 1e-12) & (w > tol))[0][-1]
    assert table.loc[1, "settling_time"] == pytest.approx(damped.t[last_over + 1] - 0.5, abs=1e-12)
    assert 0.0 < table.loc[1, "settling_time"] < 3.5


def test_dominant_frequency_of_residual_vibration_is_the_first_free_frequency():
    arm = one_link_arm(payload=0.1)
    table = sweep(arm, {"payload.mass": [0.0, 0.1, 0.3]}, torques=[fa.BangBang(0.05, 0.25, 0.5)], t_end=6.0,
                  dt=1e-3, metrics=["dominant_frequency", "free_frequencies[0]"], progress=False)
    for m, f, f1 in zip(table["payload.mass"], table["dominant_frequency"], table["free_frequencies[0]"]):
        ref = one_link_arm(payload=m).natural_frequencies(joints="free")[0]
        assert f1 == ref
        assert f == pytest.approx(ref, rel=5e-3)


def test_torque_parameters_are_addressable():
    table = sweep(one_link_arm(), {"torques[0].amplitude": [0.05, 0.1], "torques[0].end_time": [0.5, 0.8]},
                  torques=[{"type": "bang-bang", "amplitude": 0.1, "switch_time": 0.25, "end_time": 0.5}],
                  t_end=1.0, dt=1e-3, metrics=["peak_torque", "residual_vibration"], progress=False)
    np.testing.assert_array_equal(table["peak_torque"], [0.05, 0.05, 0.1, 0.1])
    direct = fa.simulate(one_link_arm(), [fa.BangBang(0.1, 0.25, 0.8)], 1.0, 1e-3)
    after = direct.t >= 0.8 - 1e-12
    assert table.loc[3, "residual_vibration"] == np.abs(direct.tip_deflections[after, 0]).max()


def test_tracking_sweep_matches_track():
    track = pytest.importorskip("flexarm.tracking").track
    spec = {"type": "rest-to-rest", "start": [0.0], "end": [1.0], "duration": 1.0}
    table = sweep(one_link_arm(), {"trajectory.duration": [0.5, 1.0]}, joint_trajectory=spec, dt=1e-3,
                  metrics=["peak_torque", "peak_tip_deflection"], progress=False)
    assert table["error"].isna().all()
    for k, duration in enumerate([0.5, 1.0]):
        jt = fa._core.JointTrajectory.rest_to_rest([0.0], [1.0], duration)
        r = track(one_link_arm(), jt, 1e-3)
        assert table.loc[k, "peak_torque"] == np.abs(r.tau).max()
        assert table.loc[k, "peak_tip_deflection"] == np.abs(r.tip_deflections).max()
    assert table.loc[0, "peak_torque"] > table.loc[1, "peak_torque"]  # faster move, more torque


def test_user_metric_callables_and_named_dict():
    table = sweep(one_link_arm(), {"payload.mass": [0.0, 0.2]}, torques=bang(), t_end=0.6, dt=1e-3,
                  metrics={"final_x": lambda r: r.end_effector[-1, 0], "peak": "peak_tip_deflection"},
                  progress=False)
    direct = fa.simulate(one_link_arm(payload=0.2), bang(), 0.6, 1e-3)
    assert table.loc[1, "final_x"] == direct.end_effector[-1, 0]
    assert table.loc[1, "peak"] == np.abs(direct.tip_deflections).max()
    assert list(table.columns) == ["payload.mass", "final_x", "peak", "error", "case_id"]


def test_sweep_to_xarray_of_explicit_variants_and_unsorted_grids():
    # MultiIndex.from_product and Dataset.from_dataframe did not match the NaN of a key a variant
    # leaves unset (one variant lost, the other put at the wrong value) and sorted the coordinates
    pytest.importorskip("xarray")
    base = fa.load_model(PRESET).to_dict()

    def locked0(mass=None, length=None):
        d = fa.load_model(PRESET).to_dict()
        if mass is not None:
            d["payload"]["mass"] = mass
        if length is not None:
            d["links"][0]["length"] = length
        return fa.Arm.from_dict(d).natural_frequencies(None, "locked")[0]

    assert base["payload"]["mass"] != 0.3 and base["links"][0]["length"] != 0.4
    table = sweep(PRESET, [{"payload.mass": 0.3}, {"links[0].length": 0.4}], metrics=["locked_frequencies[0]"],
                  progress=False)
    ds = fa.sweep_to_xarray(table)["locked_frequencies[0]"]
    assert dict(ds.sizes) == {"payload.mass": 2, "links[0].length": 2}  # (0.3, unset) and (unset, 0.4)
    assert ds["payload.mass"].values[0] == 0.3 and np.isnan(ds["payload.mass"].values[1])
    assert np.isnan(ds["links[0].length"].values[0]) and ds["links[0].length"].values[1] == 0.4
    assert float(ds.values[0, 0]) == pytest.approx(locked0(mass=0.3), rel=1e-12)
    assert float(ds.values[1, 1]) == pytest.approx(locked0(length=0.4), rel=1e-12)
    assert np.isnan(ds.values[0, 1]) and np.isnan(ds.values[1, 0])  # combinations absent from the table
    grid = sweep(PRESET, {"payload.mass": [0.3, 0.0, 0.1]}, metrics=["locked_frequencies[0]"], progress=False)
    ds = fa.sweep_to_xarray(grid)["locked_frequencies[0]"]
    np.testing.assert_array_equal(ds["payload.mass"], [0.3, 0.0, 0.1])  # the order of first appearance
    np.testing.assert_allclose(ds.values, [locked0(mass=m) for m in (0.3, 0.0, 0.1)], rtol=1e-12)


# --- failures --------------------------------------------------------------


def test_failed_cases_are_reported_in_their_rows():
    limit = fa.stable_step(fa.load_model(PRESET).arm)
    variants = [{"payload.mass": 0.1}, {"dt": 2 * limit}, {"payload.mass": -1.0}, {"links[0].modes": 1.5},
                {"payload.mass": 0.3}]
    table = sweep(PRESET, variants, t_end=0.5, metrics=["peak_tip_deflection", "free_frequencies"],
                  progress=False)
    assert table.loc[[0, 4], "error"].isna().all()
    assert "largest stable step" in table.loc[1, "error"]
    assert "payload.mass" in table.loc[2, "error"] and ">= 0" in table.loc[2, "error"]
    assert "links[0].modes" in table.loc[3, "error"]
    assert table.loc[[2, 3], "peak_tip_deflection"].isna().all()
    assert table.loc[[0, 4], "peak_tip_deflection"].notna().all()
    # the unstable case's arm is valid: its frequencies are there
    assert not math.isnan(table.loc[1, "free_frequencies[0]"])


def test_a_raising_metric_fails_only_its_case():
    def picky(run):
        if run.arm.payload.mass > 0.15:
            raise RuntimeError("too heavy")
        return 1.0

    table = sweep(one_link_arm(), {"payload.mass": [0.1, 0.2]}, torques=bang(), t_end=0.3, dt=1e-3,
                  metrics=[picky, "peak_torque"], progress=False)
    assert table.loc[0, "error"] is None and table.loc[0, "picky"] == 1.0
    assert "too heavy" in table.loc[1, "error"] and math.isnan(table.loc[1, "peak_torque"])


# --- local vs Dask -------------------------------------------------------------


def test_local_and_dask_local_cluster_give_identical_numbers():
    distributed = pytest.importorskip("distributed")
    limit = fa.stable_step(fa.load_model(PRESET).arm)
    variations = [{"payload.mass": 0.0}, {"payload.mass": 0.25, "links[1].flexural_rigidity": 2.0},
                  {"payload.mass": 0.5, "modes": 1}, {"dt": 3 * limit}, {"torques[0].amplitude": 0.2}]
    metrics = ["peak_tip_deflection", "residual_vibration", "settling_time", "peak_torque", "dominant_frequency",
               "free_frequencies"]
    local = sweep(PRESET, variations, t_end=2.5, metrics=metrics, progress=False)
    # workers are new processes: make the flexarm this test imports importable there too
    pkg_root = str(Path(fa.__file__).resolve().parents[1])
    old = os.environ.get("PYTHONPATH")
    os.environ["PYTHONPATH"] = os.pathsep.join([pkg_root] + ([old] if old else []))
    try:
        with distributed.LocalCluster(n_workers=2, threads_per_worker=1, processes=True,
                                      dashboard_address=None) as cluster, distributed.Client(cluster) as client:
            remote = sweep(PRESET, variations, t_end=2.5, metrics=metrics, client=client, chunk_size=2,
                           progress=False)
            workers = set(client.run(lambda: os.getpid()).values())
    finally:
        if old is None:
            os.environ.pop("PYTHONPATH")
        else:
            os.environ["PYTHONPATH"] = old
    assert len(workers) == 2 and os.getpid() not in workers
    pd.testing.assert_frame_equal(local, remote, check_exact=True)
    assert local["error"].notna().sum() == 1 and "stable step" in local.loc[3, "error"]


# --- checkpoints ---------------------------------------------------------------


@pytest.mark.parametrize("suffix", [".npz", ".parquet"])
def test_resume_skips_finished_cases(tmp_path, suffix):
    if suffix == ".parquet":
        pytest.importorskip("pyarrow")
    path = tmp_path / f"sweep{suffix}"
    first = Counter()
    kw = dict(torques=bang(), t_end=0.6, dt=1e-3, checkpoint=path, progress=False)
    a = sweep(one_link_arm(), {"payload.mass": [0.0, 0.1, 0.2]}, metrics=[first, "peak_tip_deflection"], **kw)
    assert first.calls == 3 and path.exists()
    assert len(read_checkpoint(path)) == 3
    second = Counter()
    b = sweep(one_link_arm(), {"payload.mass": [0.0, 0.1, 0.2, 0.3, 0.4]}, metrics=[second, "peak_tip_deflection"],
              **kw)
    assert second.calls == 2  # only the two new payloads ran
    pd.testing.assert_frame_equal(a, b.iloc[:3], check_exact=True)
    third = Counter()
    c = sweep(one_link_arm(), {"payload.mass": [0.0, 0.1, 0.2, 0.3, 0.4]}, metrics=[third, "peak_tip_deflection"],
              **kw)
    assert third.calls == 0
    pd.testing.assert_frame_equal(b, c, check_exact=True)
    # a metric the checkpoint rows do not have: those cases run again
    fourth = Counter()
    d = sweep(one_link_arm(), {"payload.mass": [0.0, 0.1]}, metrics=[fourth, "peak_torque"], **kw)
    assert fourth.calls == 2 and (d["peak_torque"] == 0.1).all()


def test_interrupt_keeps_finished_chunks_and_rerun_resumes(tmp_path):
    path = tmp_path / "sweep.npz"
    masses = [0.0, 0.1, 0.2, 0.3, 0.4, 0.5]
    kw = dict(torques=bang(), t_end=0.4, dt=1e-3, checkpoint=path, chunk_size=2, progress=False)
    interrupted = Counter(interrupt_at=5)  # during the third chunk
    with pytest.raises(KeyboardInterrupt):
        sweep(one_link_arm(), {"payload.mass": masses}, metrics=[interrupted, "peak_tip_deflection"], **kw)
    saved = read_checkpoint(path)
    assert sorted(saved["payload.mass"]) == [0.0, 0.1, 0.2, 0.3]
    rerun = Counter()
    table = sweep(one_link_arm(), {"payload.mass": masses}, metrics=[rerun, "peak_tip_deflection"], **kw)
    assert rerun.calls == 2
    fresh = sweep(one_link_arm(), {"payload.mass": masses}, torques=bang(), t_end=0.4, dt=1e-3,
                  metrics=[Counter(), "peak_tip_deflection"], progress=False)
    pd.testing.assert_frame_equal(table, fresh, check_exact=True)


def test_failed_cases_are_checkpointed_and_retried_on_request(tmp_path):
    path = tmp_path / "sweep.npz"
    kw = dict(torques=bang(), t_end=0.3, dt=1e-3, checkpoint=path, progress=False)
    variants = [{"payload.mass": 0.1}, {"payload.mass": -0.1}]
    counter = Counter()
    a = sweep(one_link_arm(), variants, metrics=[counter], **kw)
    assert counter.calls == 1 and "payload.mass" in a.loc[1, "error"]
    b = sweep(one_link_arm(), variants, metrics=[counter], **kw)
    pd.testing.assert_frame_equal(a, b)
    c = sweep(one_link_arm(), variants, metrics=[counter], retry_failed=True, **kw)
    assert counter.calls == 1  # the failure is deterministic: run again, fails again, no metric call
    assert c.loc[1, "error"] == a.loc[1, "error"]


def test_trajectories_are_kept_and_restored_from_the_checkpoint(tmp_path):
    path = tmp_path / "sweep.npz"
    kw = dict(torques=bang(), t_end=0.3, dt=1e-3, checkpoint=path, trajectories=True, progress=False,
              metrics=["peak_tip_deflection"])
    a = sweep(one_link_arm(), {"payload.mass": [0.0, 0.2]}, **kw)
    b = sweep(one_link_arm(), {"payload.mass": [0.0, 0.2]}, **kw)
    for ta, tb in zip(a["trajectory"], b["trajectory"]):
        np.testing.assert_array_equal(ta.q, tb.q)
        np.testing.assert_array_equal(ta.tip_deflections, tb.tip_deflections)
    assert b.loc[1, "trajectory"].arm.payload.mass == 0.2


def test_progress_bar(capsys):
    sweep(one_link_arm(), {"payload.mass": [0.0, 0.1]}, torques=bang(), t_end=0.2, dt=1e-3,
          metrics=["peak_torque"], progress=True)
    err = capsys.readouterr().err
    assert "sweep" in err and "2/2" in err


# --- the documented example ------------------------------------------------------


def test_payload_sweep_example(tmp_path):
    spec = importlib.util.spec_from_file_location("payload_sweep", ROOT / "examples" / "payload_sweep.py")
    example = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(example)
    out = tmp_path / "payload.png"
    peak = example.main([str(out)])
    assert out.stat().st_size > 10_000
    # The example's number (peak tip deflection at 0.5 kg) against a direct
    # simulation of that arm with the preset's inputs, outside the sweep.
    model = fa.load_model(PRESET)
    base = model.arm
    arm_05 = fa.Arm(base.links, base.hubs, fa.Payload(0.5, base.payload.inertia))
    direct = fa.simulate(arm_05, model.make_torques(), **model.simulation)
    assert peak == pytest.approx(float(np.abs(direct.tip_deflections).max()), rel=1e-12)
    table = example.run(points=3, progress=False)
    arm = fa.load_model(PRESET).arm
    # payload 0.25 kg, built directly
    heavy = fa.Arm(arm.links, arm.hubs, fa.Payload(0.25, arm.payload.inertia))
    np.testing.assert_array_equal(table.loc[1, [f"free_frequencies[{k}]" for k in range(4)]].to_numpy(float),
                                  heavy.natural_frequencies(joints="free"))
    # frequencies fall as the payload grows
    assert (np.diff(table["free_frequencies[0]"]) < 0).all() and (np.diff(table["locked_frequencies[0]"]) < 0).all()


def test_parquet_checkpoint_without_pyarrow_falls_back_to_npz(tmp_path, monkeypatch):
    sweep_module = sys.modules["flexarm.sweep.checkpoint"]  # (the name flexarm.sweep is the function)

    monkeypatch.setattr(sweep_module, "_parquet_available", lambda: False)
    with pytest.warns(RuntimeWarning, match="pyarrow"):
        table = sweep(one_link_arm(), {"payload.mass": [0.0, 0.1]}, torques=bang(), t_end=0.2, dt=1e-3,
                      metrics=["peak_torque"], checkpoint=tmp_path / "s.parquet", progress=False)
    assert not (tmp_path / "s.parquet").exists()
    saved = read_checkpoint(tmp_path / "s.npz")
    assert list(saved["case_id"]) == list(table["case_id"]) and (saved["peak_torque"] == 0.1).all()


def test_a_tracking_sweeps_worker_stops_when_cancelled():
    # Signals reach only the main thread: a sweep's tracks on worker threads ran to their end after
    # a Ctrl-C (seconds for long tracks). The main thread now sets an event their polls read.
    import threading

    from flexarm.sweep import chunk

    arm = fa.load_model(PRESET).arm
    spec = {"type": "rest-to-rest", "start": [0.0, 0.0], "end": [1.0, 0.5], "duration": 2.0}
    item = ({}, arm, spec, {"dt": 1e-4})
    cancel = threading.Event()
    result, t_u = chunk._track_or_error(item, cancel)  # not set: the whole track
    assert result.t[-1] == pytest.approx(2.0) and t_u == pytest.approx(2.0)
    cancel.set()
    worker = {}

    def run():
        try:
            chunk._track_or_error(item, cancel)
        except KeyboardInterrupt as err:
            worker["error"] = err

    t = threading.Thread(target=run)
    t.start()
    t.join()
    assert "cancelled" in str(worker.get("error")), worker
    assert getattr(__import__("flexarm.tracking").tracking.CANCEL, "event", None) is None  # this thread's: untouched
