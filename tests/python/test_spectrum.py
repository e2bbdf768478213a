"""Spectra and resonance tables: the resolution comes from the record, peaks
are only those that stand out of the spectrum, and each is matched to a
predicted frequency within a tolerance of two resolution bins.

Truth: synthetic signals whose sinusoids are known by construction, and for
the De Luca-Siciliano preset the arm's natural frequencies from the
linearisation (docs/theory.md §13), computed without the simulation."""

from __future__ import annotations

import re

import numpy as np
import pytest

import flexarm
from flexarm import analysis as an
from flexarm.report import build_report

FS = 1000.0


def tones(freqs, amps, duration, noise=0.0, seed=0):
    t = np.arange(0.0, duration, 1.0 / FS)
    rng = np.random.default_rng(seed)
    phases = rng.uniform(0, 2 * np.pi, len(freqs))
    y = sum(a * np.sin(2 * np.pi * f * t + ph) for f, a, ph in zip(freqs, amps, phases))
    return t, y + noise * rng.standard_normal(t.size)


def test_resolution_is_one_over_the_record():
    t, y = tones([5.0], [1.0], 6.0)
    f, _ = an.power_spectral_density(y, t)
    assert an.welch_segment(t.size) == t.size
    assert f[1] - f[0] == pytest.approx(1.0 / (t.size / FS))
    assert an.spectral_resolution(FS, t.size) == pytest.approx(FS / t.size)
    # zero-padding refines the grid, not the resolution
    fp, _ = an.power_spectral_density(y, t, pad=4)
    assert fp[1] - fp[0] == pytest.approx((f[1] - f[0]) / 4)
    with pytest.raises(ValueError, match="pad"):
        an.power_spectral_density(y, t, pad=0)


def test_two_tones_five_bins_apart_are_resolved():
    # 0.8 Hz apart in a 6 s record: 4.8 bins of 1/6 Hz (half-length segments would give 2.4)
    t, y = tones([10.0, 10.8], [1.0, 1.0], 6.0)
    f, p = an.power_spectral_density(y, t)
    peaks = an.find_resonance_peaks(f, p)
    np.testing.assert_allclose(peaks["frequency [Hz]"], [10.0, 10.8], atol=0.5 / 6.0)


@pytest.mark.parametrize("seed", range(4))
def test_known_sinusoids_in_noise_give_exactly_those_peaks(seed):
    # white noise 2e-9 /Hz: about 1e-9 of the largest peak, so above the relative-height
    # limit (1e-10): only the local-floor rule keeps the noise out of the table
    freqs, amps = [3.0, 11.3, 47.0, 180.0], [1.0, 0.03, 3e-3, 1e-3]
    t, y = tones(freqs, amps, 8.0, noise=1e-3, seed=seed)
    f, p = an.power_spectral_density(y, t)
    assert np.median(p) / p.max() > 1e-10
    peaks = an.find_resonance_peaks(f, p)
    res = 1.0 / 8.0
    assert len(peaks) == len(freqs), peaks
    np.testing.assert_allclose(peaks["frequency [Hz]"], freqs, atol=0.5 * res)
    # relative PSD of two tones = their amplitude ratio squared (same window)
    assert peaks["relative PSD"].iloc[1] == pytest.approx(0.03 ** 2, rel=0.4)
    assert (peaks["above floor [dec]"] >= an.PEAK_FLOOR_DECADES).all()


def test_peaks_far_below_the_largest_are_dropped():
    # no noise: a tone 1e-6 in amplitude (1e-12 in PSD) below the largest stands out locally
    # but is below the relative-height limit of 1e-10
    t, y = tones([4.0, 60.0, 90.0], [1.0, 1e-4, 1e-6], 8.0)
    f, p = an.power_spectral_density(y, t)
    peaks = an.find_resonance_peaks(f, p)
    np.testing.assert_allclose(peaks["frequency [Hz]"], [4.0, 60.0], atol=1 / 16)
    assert len(an.find_resonance_peaks(f, p, relative_height=1e-14)) == 3
    assert len(an.find_resonance_peaks(f, p, f_max=50.0)) == 1


def test_match_peaks_within_tolerance_prefers_the_first_set():
    import pandas as pd

    peaks = pd.DataFrame({"frequency [Hz]": [1.0, 2.05, 5.0]})
    m = an.match_peaks(peaks, {"free": [1.1, 2.2], "locked": [2.0, 4.0]}, tolerance=0.2)
    assert list(m["predicted mode"]) == ["free 1", "free 2", ""]
    np.testing.assert_allclose(m["nearest predicted [Hz]"], [1.1, 2.2, np.nan])
    m = an.match_peaks(peaks, {"free": [1.1, 2.2], "locked": [2.0, 4.0]}, tolerance=0.12)
    assert list(m["predicted mode"]) == ["free 1", "locked 1", ""]
    np.testing.assert_allclose(m["Δf [Hz]"], [-0.1, 0.05, np.nan], atol=1e-12)


@pytest.fixture(scope="module")
def deluca(tmp_path_factory):
    # The linear model, explicitly: these are the resonances the classical
    # assumed-mode model shows (with geometric stiffening the residual motion
    # of the turning arm shifts the fourth free mode to 28.97 Hz and weakens it
    # in tip[0] below the peak rule; test_deluca_stiffened_peaks checks that run).
    text = flexarm.preset_path("deluca-siciliano-1991").read_text()
    path = tmp_path_factory.mktemp("deluca") / "linear.toml"
    path.write_text("geometric_stiffening = false\n" + text)
    model = flexarm.load_model(path)
    assert not model.arm.geometric_stiffening
    run = flexarm.simulate(model.arm, model.make_torques(), **model.simulation)  # 6 s, tolerance 1e-3, 1 ms output
    return model, run


def test_deluca_stiffened_peaks_are_matched_resonances():
    model = flexarm.load_model("deluca-siciliano-1991")
    assert model.arm.geometric_stiffening
    run = flexarm.simulate(model.arm, model.make_torques(), **model.simulation)
    res = an.resonance_table(run, model.arm, "tip[1]")
    peaks = res["peaks"]
    # every peak is a resonance of the arm; the fundamental leads
    assert list(peaks["predicted mode"])[:2] == ["free 1", "free 2"]
    assert all(m.startswith("free ") for m in peaks["predicted mode"])
    assert peaks["frequency [Hz]"].iloc[0] == pytest.approx(1.42, abs=0.05)


def test_deluca_tip0_peaks_are_the_real_resonances(deluca):
    model, run = deluca
    res = an.resonance_table(run, model.arm, "tip[0]")
    free = model.arm.natural_frequencies(run.q[-1], "free")
    spacing = run.t[1] - run.t[0]  # the output spacing (in the tolerance mode run.dt is the step)
    assert res["resolution"] == pytest.approx(1.0 / (run.t[-1] - run.t[0] + spacing))
    assert res["tolerance"] == pytest.approx(2 * res["resolution"])
    peaks = res["peaks"]
    # the fundamental and the fourth free mode (1.42 and 29.3 Hz), nothing else anywhere
    assert list(peaks["predicted mode"]) == ["free 1", "free 4"]
    np.testing.assert_allclose(peaks["frequency [Hz]"], free[[0, 3]], atol=res["tolerance"])
    np.testing.assert_allclose(peaks["frequency [Hz]"], [1.42, 29.3], atol=0.05)
    assert (peaks["relative PSD"] >= 1e-10).all()
    # the locked 1.97 Hz mode is not matched to the 1.42 Hz peak
    assert np.isnan(res["table"]["peak near locked [Hz]"].iloc[1])


@pytest.mark.parametrize("signal, modes", [("tip[1]", ["free 1", "free 2", "free 4"]),
                                           ("q[5]", ["free 1", "free 2", "free 3", "free 4"])])
def test_deluca_other_signals_show_their_modes(deluca, signal, modes):
    model, run = deluca
    res = an.resonance_table(run, model.arm, signal)
    free = model.arm.natural_frequencies(run.q[-1], "free")
    assert list(res["peaks"]["predicted mode"]) == modes
    idx = [int(m.split()[1]) - 1 for m in modes]
    np.testing.assert_allclose(res["peaks"]["frequency [Hz]"], free[idx], atol=res["tolerance"])


def test_deluca_report_peak_table_and_simulation_line(deluca):
    model, run = deluca
    text = build_report(model, run, model.torques, dict(model.simulation), convergence=False)
    section = text[text.index("<h3>Peaks found</h3>"):]
    table = section[section.index("<table"):section.index("</table>")]
    rows = re.findall(r"<tr[^>]*>(.*?)</tr>", table, flags=re.S)
    cells = [c for c in (re.findall(r"<td>(.*?)</td>", r, flags=re.S) for r in rows) if c]
    assert [float(c[0]) for c in cells] == pytest.approx([1.42, 29.3], abs=0.05)
    assert [c[6] for c in cells] == ["free 1", "free 4"]
    assert "resolution 0.1666 Hz" in text
    sim = re.search(r"<p>Simulation: (.*?)</p>", text).group(1)
    assert sim.count("rk4") == 1 and sim.count("method") == 1


def test_spectrum_arguments_are_checked_by_name():
    t = np.linspace(0.0, 1.0, 101)
    y = np.sin(2 * np.pi * 10 * t)
    for kwargs, match in (({"nperseg": 0}, "nperseg"), ({"nperseg": 2.5}, "nperseg"), ({"nperseg": 4}, "nperseg"),
                          ({"detrend": "quadratic"}, "detrend")):
        with pytest.raises(ValueError, match=match):
            an.power_spectral_density(y, t, **kwargs)
    with pytest.raises(ValueError, match="non-finite"):
        an.power_spectral_density(np.where(t > 0.5, np.nan, y), t)
    with pytest.raises(ValueError, match="fs"):
        an.power_spectral_density(y, fs="100")
    f, p = an.power_spectral_density(y, t)
    with pytest.raises(ValueError, match="count"):
        an.find_resonance_peaks(f, p, count=-1)
    assert len(an.find_resonance_peaks(f, p, f_min=None)) >= 1
