"""flexarm.study: the rigid-vs-flexible torque study (a reduced run for speed)."""

import numpy as np
import pandas as pd
import pytest

import flexarm


@pytest.fixture(scope="module")
def small_study(tmp_path_factory):
    out = tmp_path_factory.mktemp("study")
    res = flexarm.study(payloads=(1.0,), planes=("horizontal", "vertical"), cases=("rigid-rigid", "flexible-flexible"),
                        modes=1, steps=50, out_dir=out)
    return res, out


def test_tables_layout_and_reference(small_study):
    res, _ = small_study
    assert set(res.tables) == {(c, 1.0, p) for c in ("rigid-rigid", "flexible-flexible") for p in ("horizontal", "vertical")}
    t = res.table("rigid-rigid", 1.0, "horizontal")
    assert list(t.columns) == ["MIN", "MAX", "AVG", "RMS"]
    for row in ("Joint 1 torque [N m]", "Joint 2 reaction force [N]", "Link 1 CoM position [m]",
                "Link 2 CoM acceleration [m/s²]", "End effector velocity [m/s]"):
        assert row in t.index
    # Link 1's centre of mass of a rigid arm is always l1/2 from the base.
    assert t.loc["Link 1 CoM position [m]", "MIN"] == pytest.approx(0.15, abs=1e-14)
    assert t.loc["Link 1 CoM position [m]", "MAX"] == pytest.approx(0.15, abs=1e-14)
    # The end effector travels the (reach-limited) line: 0.5 m to 0.699 m from the base.
    assert t.loc["End effector position [m]", "MIN"] == pytest.approx(0.5, abs=1e-12)
    assert t.loc["End effector position [m]", "MAX"] == pytest.approx(0.699, abs=1e-12)
    assert res.settings["end"] == pytest.approx([0.699, 0.0])
    pct = res.percent_change[("rigid-rigid", 1.0, "vertical")]
    assert np.nanmax(np.abs(pct.to_numpy())) == 0.0
    assert len(res.results[("rigid-rigid", 1.0, "horizontal")].t) == 51


def test_flexible_case_and_summary(small_study):
    res, _ = small_study
    s = res.summary
    assert isinstance(s, pd.DataFrame) and len(s) == 4
    flex = s[(s["case"] == "flexible-flexible") & (s["plane"] == "vertical")].iloc[0]
    assert 5 < flex["first frequency [Hz]"] < 100  # a stiff steel arm: tens of Hz
    assert flex["max |w_1(l)| [mm]"] > 0
    # In the vertical plane the torques are dominated by gravity: flexibility changes them little.
    assert abs(flex["rms tau_1 change [%]"]) < 2


def test_files_written(small_study):
    res, out = small_study
    names = {p.name for p in res.files}
    assert "study.md" in names and "summary.csv" in names
    assert "flexible-flexible_1kg_vertical.csv" in names
    assert "torques_1kg_horizontal.png" in names
    back = pd.read_csv(out / "flexible-flexible_1kg_vertical.csv", index_col="quantity")
    np.testing.assert_allclose(back.to_numpy(), res.table("flexible-flexible", 1.0, "vertical").to_numpy(), rtol=1e-12)
    text = (out / "study.md").read_text()
    assert "MIN" in text and "flexible-flexible" in text


def test_all_cases_and_bad_input():
    with pytest.raises(ValueError, match="case"):
        flexarm.study(cases=("rigid",), out_dir=None)
    with pytest.raises(ValueError, match="planes"):
        flexarm.study(planes=("diagonal",))
    with pytest.raises(ValueError, match="payloads"):
        flexarm.study(payloads=(-1.0,))
    with pytest.raises(ValueError, match="time_scaling"):
        flexarm.study(time_scaling="septic")
    with pytest.raises(ValueError, match="dt"):
        flexarm.study(dt=0.003, cases=("rigid-rigid",), planes=("horizontal",), payloads=(1.0,))
    res = flexarm.study(cases="all", payloads=(1.0,), planes=("horizontal",), modes=1, steps=20)
    assert {k[0] for k in res.tables} == {"rigid-rigid", "rigid-flexible", "flexible-rigid", "flexible-flexible"}


def test_study_names_its_own_arguments_in_its_refusals():
    # an Arm for links was "'Arm' object is not iterable"; two damping ratios against modes=3 named
    # only "link.damping_ratio"
    arm = flexarm.load_model("deluca-siciliano-1991").arm
    with pytest.raises(ValueError, match=r"links = an Arm is invalid: .*links=arm\.links, hubs=arm\.hubs"):
        flexarm.study(arm)
    links = [flexarm.Link(0.5, 0.2, 1.0, modes=2, damping_ratio=[0.01, 0.02]) for _ in range(2)]
    with pytest.raises(ValueError, match=r"links\[0\]\.damping_ratio has 2 values .* study's modes = 3"):
        flexarm.study(links, modes=3, plots=False, payloads=(1.0,), planes=("horizontal",),
                      cases=("flexible-flexible",))
