"""The monitor's meter indicators (torque_rise, temperature_rate) and the optional meter stream."""

import json
import math

import numpy as np
import pytest

from seal_monitor_pkg.core.analyser import SealAnalyser, film_shear_integral
from seal_monitor_pkg.core.bag import BlockBagWriter
from seal_monitor_pkg.core.offline import analyze_to_dir
from seal_monitor_pkg.core.settings import MonitorSettings, SettingsError
from seal_sim_pkg.core import model
from seal_sim_pkg.core.rig import frame_series
from seal_sim_pkg.core.simulation import Simulation
from seal_sim_pkg.interface.contract import (
    CONTACT_CHANNELS,
    METER_CHANNELS,
    OK,
    TILT_CHANNELS,
    film_channels,
)

from conftest import preset

pytestmark = pytest.mark.unit


def _blocks(p, seconds, block_s=0.01):
    """(tilt, film, contact, meters) rows per 10 ms block of an offline run, as the node's."""
    sim = Simulation(p)
    t = 0.0
    while t < seconds - 1e-9:
        t += block_s
        b = frame_series(sim.advance(t), sim.sample_rate, sim.meter_stride)
        yield b.tilt, b.film, b.contact, b.meters


def _analyser(p, **over):
    return SealAnalyser(
        MonitorSettings(surface_sigma=p.surface_sigma, clearance=p.clearance).replace(**over)
    )


def _feed(an, blocks, meters=True, torque_factor=None, temperature=None):
    for tilt, film, contact, met in blocks:
        an.feed("tilt", TILT_CHANNELS, tilt)
        an.feed("film", film_channels(3), film)
        an.feed("contact", CONTACT_CHANNELS, contact)
        if meters and met.shape[0]:
            met = met.copy()
            if torque_factor is not None:
                met[:, METER_CHANNELS.index("friction_torque")] *= torque_factor(met[:, 0])
            if temperature is not None:
                met[:, METER_CHANNELS.index("face_temperature")] = temperature(met[:, 0])
            an.feed("meters", METER_CHANNELS, met)


def test_without_the_meter_stream_the_monitor_runs_as_before():
    """An old bag or a rig without meters: the meter indicators stay unset, never STALE."""
    p = preset("set1_no_contact")
    blocks = list(_blocks(p, 1.5))  # the torque baseline forms over the first second
    a, b = _analyser(p), _analyser(p)
    _feed(a, blocks, meters=False)
    _feed(b, blocks, meters=True)
    assert a.overall_level == OK and b.overall_level == OK
    assert math.isnan(a.values["torque_rise"]) and math.isnan(a.values["temperature_rate"])
    assert math.isfinite(b.values["torque_rise"]) and math.isfinite(b.values["temperature_rate"])
    # the other indicators do not depend on the meters at all
    for name in ("film_margin", "contact_force", "nonsync_fraction", "poincare_scatter"):
        assert a.values[name] == b.values[name], name
    assert [e.t for e in a.events] == [e.t for e in b.events]
    assert a.status().values["torque_rise_level"] == "OK"


def test_a_torque_rise_against_the_baseline_alarms_and_holds_while_it_lasts():
    p = preset("set1_no_contact")
    an = _analyser(p)
    _feed(an, _blocks(p, 3.0), torque_factor=lambda t: np.where(t >= 2.0, 1.3, 1.0))
    ev = [e for e in an.events if e.indicator == "torque_rise"]
    assert ev and ev[0].level == 1 and 2.0 <= ev[0].t <= 2.03  # within 3 frames (one waits)
    assert an.channels["torque_rise"].level == 1  # the baseline held: still alarmed at 3 s
    assert an.values["torque_rise"] == pytest.approx(0.3, abs=0.1)  # largest of the block
    assert an.overall_level == 1 and "torque_rise" in an.overall_message


def test_a_fast_face_temperature_rise_alarms():
    p = preset("set1_no_contact")
    an = _analyser(p)
    _feed(
        an,
        _blocks(p, 3.0),
        temperature=lambda t: 300.0 + np.where(t > 1.5, 12.0 * (t - 1.5), 0.0),
    )
    ev = [e for e in an.events if e.indicator == "temperature_rate"]
    assert [e.level for e in ev][:2] == [1, 2]  # 12 K/s: above 4 (WARN) and 10 K/s (ERROR)
    assert an.values["temperature_rate"] == pytest.approx(12.0, rel=1e-6)


def test_bad_meter_blocks_are_ignored_without_stale_or_alarm():
    p = preset("set1_no_contact")
    an = _analyser(p)
    blocks = list(_blocks(p, 1.0))
    for i, (tilt, film, contact, met) in enumerate(blocks):
        an.feed("tilt", TILT_CHANNELS, tilt)
        an.feed("film", film_channels(3), film)
        an.feed("contact", CONTACT_CHANNELS, contact)
        if i % 3 == 0:
            met = met.copy()
            met[:, 3] = np.nan
        an.feed("meters", METER_CHANNELS, met if i % 5 else met[:, :2])  # some lack channels
    assert an.overall_level == OK
    assert an.unusable.get("meters", 0) > 0


def test_the_film_shear_integral_is_the_viscous_torque_over_mu_n():
    """J of the monitor's plane film equals the model's viscous torque / (mu n)."""
    p = preset("set1_no_contact", rotor_runout=1.0e-3, static_misalignment=1.0e-3)
    setup = model.setup_model(p)
    y = model.initial_state(p)
    y[0] = 1.08e-3  # relative tilt 0.08 mrad at psi = 0: r_o gamma* = 0.64 C0
    h_min, _ = model.minimum_film_thickness(setup.const, y)
    _, t_v, _ = model.film_losses(setup, y)
    s = MonitorSettings(surface_sigma=p.surface_sigma, clearance=p.clearance, coning=p.coning)
    j = film_shear_integral(s, float(y[2]), h_min, p.coning)
    assert j == pytest.approx(t_v / (p.viscosity * p.shaft_speed), rel=2e-3)


@pytest.mark.parametrize(
    ("name", "value", "text"),
    [("torque_baseline_s", 0.0, "(0, 3600] s"), ("temperature_rate_window_s", 0.02, "[0.03, 600]")],
)
def test_bad_meter_settings_are_refused(name, value, text):
    with pytest.raises(SettingsError) as err:
        MonitorSettings(**{name: value})
    assert f"'{name}'" in str(err.value) and text in str(err.value)


@pytest.mark.slow  # two reports with their figures: 5 s
def test_offline_report_of_bags_with_and_without_the_meter_stream(tmp_path):
    p = preset("set1_light_contact")
    blocks = list(_blocks(p, 0.6))
    for with_meters in (False, True):
        bag = tmp_path / f"bag_{with_meters}"
        with BlockBagWriter(bag) as w:
            w.write_seal_report(0.0, p.surface_sigma, p.clearance)
            for tilt, film, contact, met in blocks:
                w.write_blocks(tilt, film, contact)
                if with_meters:
                    w.write_meters(met)
        out = tmp_path / f"report_{with_meters}"
        summary = analyze_to_dir(bag, out)
        assert (out / "meters.png").is_file() == with_meters
        assert ("friction_torque_Nm" in summary) == with_meters
        assert summary["h_min_over_sigma_min"] < 4.0  # the rest of the report as before
        if with_meters:
            mean = summary["friction_torque_Nm"]["mean"]
            assert 0.1 < mean < summary["friction_torque_Nm"]["max"]
        assert json.loads((out / "summary.json").read_text())["samples"] > 0


def test_meter_rows_are_read_against_their_own_frame_whatever_the_arrival_order():
    """The simulator publishes a frame's meters after its tilt, film and contact blocks, so the
    frame is analysed before its meter rows come: they must still be read against its film
    (they were read against the next frame's), as when they come first."""
    p = preset("set1_light_contact")
    blocks = list(_blocks(p, 1.5))
    first, last = _analyser(p), _analyser(p)
    for k, (tilt, film, contact, met) in enumerate(blocks):
        final = k == len(blocks) - 1  # no meters: the values of both show the same rows
        if not final:
            first.feed("meters", METER_CHANNELS, met)
        for an in (first, last):
            an.feed("tilt", TILT_CHANNELS, tilt)
            an.feed("film", film_channels(3), film)
            an.feed("contact", CONTACT_CHANNELS, contact)
        if not final:
            last.feed("meters", METER_CHANNELS, met)
    assert first.meter_blocks == last.meter_blocks == len(blocks) - 1
    assert math.isfinite(first.values["torque_rise"])
    assert last.values["torque_rise"] == first.values["torque_rise"]
    assert last.values["temperature_rate"] == first.values["temperature_rate"]
