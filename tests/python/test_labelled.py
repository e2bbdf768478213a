"""Labelled exports: Trajectory / TrackingResult to xarray and pandas, sweep
tables to xarray. Values must equal the result's own arrays element for
element, coordinates and units must be right, NaN only where a link has no
such mode, and a Dataset must read back into the same Trajectory."""

from __future__ import annotations

import sys

import numpy as np
import pandas as pd
import pytest

import flexarm
from flexarm import labelled

xr = pytest.importorskip("xarray")


def uneven_arm():
    """Three links with 3, 0 (rigid) and 1 modes: the padding of δ is exercised."""
    links = [flexarm.Link(0.5, 0.2, 1.0, modes=3), flexarm.Link(0.4, 0.2, 1.5, modes=0),
             flexarm.Link(0.3, 0.2, 1.0, modes=1)]
    hubs = [flexarm.Hub(0.0, 0.1, 0.0), flexarm.Hub(0.5, 0.05, 0.0), flexarm.Hub(0.3, 0.02, 0.0)]
    return flexarm.Arm(links, hubs, flexarm.Payload(0.1, 0.0005))


@pytest.fixture(scope="module")
def run():
    arm = uneven_arm()
    torques = [flexarm.BangBang(0.1, 0.05, 0.1), flexarm.Constant(0.01), flexarm.Step(0.005, 0.02)]
    return flexarm.simulate(arm, torques, t_end=0.15, dt=5e-4, method="rk4")


def test_trajectory_to_xarray_values_coords_and_attrs(run):
    ds = run.to_xarray()
    assert dict(ds.sizes) == {"time": len(run), "joint": 3, "link": 3, "mode": 3, "axis": 2}
    np.testing.assert_array_equal(ds["time"], run.t)
    assert list(ds["joint"].values) == [0, 1, 2] and list(ds["link"].values) == [0, 1, 2]
    assert list(ds["mode"].values) == [1, 2, 3] and list(ds["axis"].values) == ["x", "y"]
    np.testing.assert_array_equal(ds["theta"].transpose("time", "joint"), run.q[:, :3])
    np.testing.assert_array_equal(ds["theta_dot"], run.qd[:, :3])
    # q = (θ0, θ1, θ2, δ0,1 δ0,2 δ0,3, δ2,1): link 1 is rigid, link 2 has one mode
    np.testing.assert_array_equal(ds["delta"].sel(link=0), run.q[:, 3:6])
    assert np.isnan(ds["delta"].sel(link=1)).all()
    np.testing.assert_array_equal(ds["delta"].sel(link=2, mode=1), run.q[:, 6])
    assert np.isnan(ds["delta"].sel(link=2, mode=[2, 3])).all()
    np.testing.assert_array_equal(ds["delta_dot"].sel(link=0, mode=2), run.qd[:, 4])
    np.testing.assert_array_equal(ds["tau"], run.tau)
    np.testing.assert_array_equal(ds["end_effector"].sel(axis="y"), run.end_effector[:, 1])
    np.testing.assert_array_equal(ds["tip_deflection"], run.tip_deflections)
    np.testing.assert_array_equal(ds["kinetic_energy"] + ds["potential_energy"], run.total_energy)
    units = {name: ds[name].attrs["units"] for name in ds.data_vars}
    assert units["theta"] == "rad" and units["tau"] == "N m" and units["tip_deflection"] == "m"
    assert units["theta_dot"] == "rad/s" and units["kinetic_energy"] == "J"
    assert ds["time"].attrs["units"] == "s"
    assert all("long_name" in ds[name].attrs for name in ds.data_vars)
    assert ds.attrs["method"] == "rk4" and ds.attrs["dt"] == 5e-4 and ds.attrs["mode_counts"] == [3, 0, 1]
    assert ds.attrs["arm"] == "3 links, modes 3+0+1, lengths 0.5, 0.4, 0.3 m"
    assert ds.attrs["n_links"] == 3 and ds.attrs["dof"] == 7


def test_trajectory_round_trip_through_xarray(run):
    back = flexarm.Trajectory.from_xarray(run.to_xarray())
    for name in flexarm.Trajectory._ARRAYS:
        np.testing.assert_array_equal(getattr(back, name), getattr(run, name), err_msg=name)
    assert back.method == "rk4" and back.dt == run.dt
    assert back.arm.dof == 7 and back.arm.mode_count(0) == 3  # rebuilt from the stored model
    with pytest.raises(ValueError, match="not a flexarm trajectory"):
        flexarm.Trajectory.from_xarray(run.to_xarray().drop_vars("delta"))


def test_a_tolerance_runs_metadata_round_trips_through_xarray():
    # dicts (the error estimate per signal) are stored as JSON and lists of strings joined: they came
    # back as strings, and max_error_estimate, summary_statistics, accuracy_line failed on them
    arm = uneven_arm()
    run = flexarm.simulate(arm, [flexarm.BangBang(0.05, 0.1, 0.2), 0.0, 0.0], 0.3, tolerance=1e-3)
    back = flexarm.Trajectory.from_xarray(run.to_xarray())
    assert back.error_estimate == run.error_estimate and back.metadata["torques"] == run.metadata["torques"]
    for key in ("error_time", "signal_scale", "run_steps"):
        assert back.metadata[key] == run.metadata[key], key
    assert back.max_error_estimate == run.max_error_estimate
    from flexarm import analysis as an
    assert an.accuracy_line(back) == an.accuracy_line(run)


def test_trajectory_to_pandas(run):
    df = run.to_pandas()
    assert df.index.name == "time"
    np.testing.assert_array_equal(df.index, run.t)
    expected_q = ["theta[0]", "theta[1]", "theta[2]", "delta[0,1]", "delta[0,2]", "delta[0,3]", "delta[2,1]"]
    np.testing.assert_array_equal(df[expected_q].to_numpy(), run.q)
    np.testing.assert_array_equal(df[[c.replace("theta", "theta_dot").replace("delta", "delta_dot")
                                      for c in expected_q]].to_numpy(), run.qd)
    np.testing.assert_array_equal(df[["tau[0]", "tau[1]", "tau[2]"]].to_numpy(), run.tau)
    np.testing.assert_array_equal(df[["end_effector_x", "end_effector_y"]].to_numpy(), run.end_effector)
    assert df.attrs["units"]["delta[0,1]"] == labelled.DELTA_UNIT and df.attrs["units"]["tau[2]"] == "N m"
    assert df.attrs["method"] == "rk4" and df.attrs["mode_counts"] == [3, 0, 1]
    assert set(df.columns) <= set(df.attrs["units"])


def test_mode_counts_needed_when_unknown(run):
    bare = flexarm.Trajectory(run.t, run.q, run.qd, run.tau, run.energy, run.end_effector, run.tip_deflections)
    with pytest.raises(ValueError, match="mode_counts"):
        bare.to_xarray()
    ds = bare.to_xarray(mode_counts=[3, 0, 1])
    np.testing.assert_array_equal(ds["delta"].sel(link=2, mode=1), run.q[:, 6])
    with pytest.raises(ValueError, match="summing to"):
        bare.to_pandas(mode_counts=[2, 0, 1])


def test_mode_counts_from_the_arm_or_refused_by_name(run):
    bare = flexarm.Trajectory(run.t, run.q, run.qd, run.tau, run.energy, run.end_effector, run.tip_deflections)
    np.testing.assert_array_equal(bare.to_xarray(uneven_arm())["delta"].sel(link=0, mode=3), run.q[:, 5])
    with pytest.raises(ValueError, match=r"mode_counts = 3 is invalid: expected the modes of each link"):
        bare.to_xarray(3)


def test_an_all_rigid_arm_round_trips_through_netcdf3(tmp_path):
    # netCDF-3 reads a dimension of length 0 as its record dimension: a Dataset with an empty
    # `mode` dimension was written by scipy's engine but could not be opened again
    arm = flexarm.Arm([flexarm.Link(0.5, 0.2, 1.0, modes=0), flexarm.Link(0.4, 0.2, 1.0, modes=0)],
                      [flexarm.Hub(0.0, 0.1, 0.0), flexarm.Hub(0.5, 0.05, 0.0)])
    rigid = flexarm.simulate(arm, [flexarm.BangBang(0.1, 0.05, 0.1), flexarm.Constant(0.01)], 0.15, 5e-4)
    ds = rigid.to_xarray()
    assert ds.sizes["mode"] == 1 and bool(ds["delta"].isnull().all())
    path = tmp_path / "rigid.nc"
    ds.to_netcdf(path, engine="scipy")
    with xr.open_dataset(path, engine="scipy") as stored:
        back = flexarm.Trajectory.from_xarray(stored.load())
    for name in flexarm.Trajectory._ARRAYS:
        np.testing.assert_array_equal(getattr(back, name), getattr(rigid, name), err_msg=name)
    assert back.arm.dof == 2


@pytest.fixture(scope="module")
def tracked():
    arm = uneven_arm()
    motion = flexarm.JointTrajectory.rest_to_rest([0.0, 0.2, -0.1], [0.3, 0.0, 0.2], 0.1)
    return flexarm.track(arm, motion, 2e-4, record_every=5)


def test_tracking_to_xarray_and_pandas(tracked, tmp_path):
    res = tracked
    ds = res.to_xarray()
    assert dict(ds.sizes) == {"time": len(res.t), "joint": 3, "link": 3, "mode": 3, "axis": 2}
    np.testing.assert_array_equal(ds["theta"], res.theta)
    np.testing.assert_array_equal(ds["theta_ddot"], res.qdd[:, :3])
    np.testing.assert_array_equal(ds["delta"].sel(link=0), res.q[:, 3:6])
    np.testing.assert_array_equal(ds["delta_ddot"].sel(link=2, mode=1), res.qdd[:, 6])
    assert np.isnan(ds["delta"].sel(link=1)).all()
    np.testing.assert_array_equal(ds["reaction_force"].transpose("time", "joint", "axis"), res.reaction_forces)
    np.testing.assert_array_equal(ds["com_velocity"].sel(link=2, axis="x"), res.com_velocity[:, 2, 0])
    np.testing.assert_array_equal(ds["deviation"], res.deviation)
    assert ds["reaction_force"].attrs["units"] == "N" and ds["theta_ddot"].attrs["units"] == "rad/s^2"
    assert ds.attrs["dt"] == 2e-4 and ds.attrs["record_every"] == 5 and ds.attrs["mode_counts"] == [3, 0, 1]
    assert ds.attrs["stable_step"] == res.stable_step
    df = res.to_pandas()
    assert df.index.name == "time"
    np.testing.assert_array_equal(df["delta_dot[0,3]"], res.qd[:, 5])
    np.testing.assert_array_equal(df["reaction_force[1]_y"], res.reaction_forces[:, 1, 1])
    np.testing.assert_array_equal(df["com_acceleration[0]_x"], res.com_acceleration[:, 0, 0])
    assert df.attrs["units"]["tau[0]"] == "N m"
    # the mode counts survive the .npz file
    res.to_npz(tmp_path / "r.npz")
    back = flexarm.TrackingResult.from_npz(tmp_path / "r.npz")
    np.testing.assert_array_equal(back.to_xarray()["delta"], ds["delta"])


def test_a_tracking_result_round_trips_through_npz_with_its_metadata(tmp_path):
    # only the mode counts came back (the tolerance mode's estimate was lost), and "r.NPZ" was
    # written as r.NPZ.npz
    arm = uneven_arm()
    jt = flexarm.JointTrajectory.rest_to_rest([0.0, 0.0, 0.0], [0.3, -0.2, 0.1], 0.3)
    res = flexarm.track(arm, jt, tolerance=1e-3)
    path = tmp_path / "r.NPZ"
    res.to_npz(path)
    assert path.is_file() and not (tmp_path / "r.NPZ.npz").exists()
    back = flexarm.TrackingResult.from_npz(path)
    for key in ("error_estimate", "tolerance", "mode_counts", "method"):
        assert back.metadata.get(key) == res.metadata.get(key), key
    np.testing.assert_array_equal(back.tau, res.tau)


@pytest.fixture(scope="module")
def sweep_table():
    base = flexarm.load_model("deluca-siciliano-1991").arm
    return flexarm.sweep(base, {"payload.mass": [0.0, 0.1, 0.3], "links[1].flexural_rigidity": [1.0, 2.0]},
                         metrics=["locked_frequencies[0]", "free_frequencies"], progress=False)


def test_sweep_to_xarray_one_dimension_per_key(sweep_table):
    table = sweep_table
    keys = ["payload.mass", "links[1].flexural_rigidity"]
    ds = labelled.sweep_to_xarray(table, keys)
    assert ds["locked_frequencies[0]"].dims == tuple(keys)
    assert dict(ds.sizes) == {"payload.mass": 3, "links[1].flexural_rigidity": 2}
    np.testing.assert_array_equal(ds["payload.mass"], [0.0, 0.1, 0.3])
    np.testing.assert_array_equal(ds["links[1].flexural_rigidity"], [1.0, 2.0])
    for _, row in table.iterrows():
        cell = ds.sel({"payload.mass": row["payload.mass"], "links[1].flexural_rigidity": row[keys[1]]})
        assert float(cell["locked_frequencies[0]"]) == row["locked_frequencies[0]"]
        assert float(cell["free_frequencies[1]"]) == row["free_frequencies[1]"]
        assert str(cell["case_id"].values) == row["case_id"]
    # the frequencies against an independent computation of one variant
    d = flexarm.load_model("deluca-siciliano-1991").to_dict()
    d["payload"]["mass"] = 0.3
    d["links"][1]["flexural_rigidity"] = 2.0
    arm = flexarm.Arm.from_dict(d)
    assert float(ds["locked_frequencies[0]"].sel({"payload.mass": 0.3, keys[1]: 2.0})) == pytest.approx(
        arm.natural_frequencies(None, "locked")[0], rel=1e-12)
    assert ds.attrs["swept_keys"] == "payload.mass; links[1].flexural_rigidity"


def test_sweep_to_xarray_gaps_keys_from_attrs_and_errors(sweep_table):
    part = sweep_table.drop(index=[1]).reset_index(drop=True)  # (0.0, 2.0) missing
    part.attrs["swept_keys"] = ["payload.mass", "links[1].flexural_rigidity"]
    ds = labelled.sweep_to_xarray(part)
    assert np.isnan(float(ds["locked_frequencies[0]"].sel({"payload.mass": 0.0, "links[1].flexural_rigidity": 2.0})))
    with pytest.raises(ValueError, match="share a combination"):
        labelled.sweep_to_xarray(sweep_table, ["payload.mass"])
    with pytest.raises(ValueError, match="not columns"):
        labelled.sweep_to_xarray(sweep_table, ["payload.mas"])
    with pytest.raises(ValueError, match="pass keys"):
        labelled.sweep_to_xarray(pd.DataFrame({"a": [1.0]}))


def test_missing_xarray_names_the_extra(run, monkeypatch):
    monkeypatch.setitem(sys.modules, "xarray", None)  # import xarray now raises ImportError
    with pytest.raises(ImportError, match=r"pip install 'flexarm\[xarray\]'"):
        run.to_xarray()
    run.to_pandas()  # pandas needs no extra


def test_export_of_a_mapping_writes_csv_values_that_read_back_exactly(run, tmp_path):
    # the .csv of a dict trajectory was written at 10 significant digits (1e-10 relative lost)
    from flexarm.export import export_trajectory

    path = export_trajectory({"t": run.t, "q": run.q, "qd": run.qd, "tau": run.tau}, uneven_arm(),
                             tmp_path / "run.csv")
    table = pd.read_csv(path)
    np.testing.assert_array_equal(table["t [s]"].to_numpy(), run.t)
    for k in range(run.dof):
        np.testing.assert_array_equal(table[f"q[{k}]"].to_numpy(), run.q[:, k])
        np.testing.assert_array_equal(table[f"qd[{k}]"].to_numpy(), run.qd[:, k])
