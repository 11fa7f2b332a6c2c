"""Section 9's Markdown from a fixture result (no flight): the targets' verdicts count the right
flights, and every number shown is the fixture's."""

import dataclasses
from pathlib import Path

from tombo import config as cfg
from tombo_experiments import dragonfly as d
from tombo_experiments.dragonfly_text import ablation_reading, markdown, still_ok, wind_ok


def flight(seed, airtime=300.0, rmse=0.1, upside=0.0):
    return d.Flight(seed, 4000 + seed, airtime, rmse, upside, 0.05, 0.01, 12.0, 25.0, 0.3, 4.0,
                    35.0, 70.0, f"seed{seed}.npz")


def fixture():
    conditions = list(d.test_winds(300.0))
    trained = [d.Trained(s, f"runs/dragonfly-seed{s}", 50, 600.0 + s, 250.0, [6.0, 11.0],
                         5e5) for s in range(5)]
    tests = {conditions[0]: [flight(0), flight(1), flight(2, rmse=0.25), flight(3, upside=0.01),
                             flight(4, airtime=120.0)],
             conditions[1]: [flight(0), flight(1), flight(2), flight(3, rmse=0.31),
                             flight(4)],
             conditions[2]: [flight(s, rmse=0.5) for s in range(5)]}
    arm = {"trained": trained[:1], "tests": {k: v[:1] for k, v in list(tests.items())[:2]}}
    wing = {"time": [0.0, 0.2], "airborne": True, "after_s": 2.0, "seconds": 0.2,
            "stroke_plane_deg": 52.0, "frequency_hz": 21.5,
            "flap_amplitude_deg": {w: 45.0 for w in ("fore_left", "fore_right", "hind_left",
                                                     "hind_right")},
            "hind_lead_deg": 175.0, "hind_lead_right_deg": 177.0,
            "attack_down_deg": {"fore_left": 58.0, "hind_left": 57.0},
            "attack_up_deg": {"fore_left": 9.0, "hind_left": 10.0}, "angles": {}}
    return {"seconds": 300.0, "quick": False, "preset": cfg.load(preset="dragonfly"),
            "main": {"trained": trained, "tests": tests}, "wing": wing,
            "ablation_generations": 20, "ablation_seconds": 60.0, "ablation_base": arm,
            "ablation": {name: arm for name in d.ABLATION}}


def test_the_verdicts_count_the_flights_that_meet_every_part_of_a_target():
    assert still_ok(flight(0), 300.0)
    assert not still_ok(flight(0, rmse=0.21), 300.0)
    assert not still_ok(flight(0, upside=0.001), 300.0)
    assert not still_ok(flight(0, airtime=299.0), 300.0)
    assert wind_ok(flight(0, rmse=0.3), 300.0) and not wind_ok(flight(0, rmse=0.31), 300.0)


def test_the_section_shows_the_fixture_and_its_verdicts():
    text = "\n".join(markdown(fixture(), Path("."), {}, 3000.0))
    assert text.startswith("## 9. The dragonfly preset - 50 min")
    # still air: seeds 0, 1 and 2 meet it (2 at 0.25 m does not: 0.2 m), 3 is upside down
    assert "0.2 m and 0 % upside down: 2 of 5: **missed**" in text
    assert "within 0.3 m RMS: 4 of 5: **met**" in text  # the wind: 4 of 5
    assert "Reported (no target): 0 of 5" in text
    assert "**35.0 W/kg** of body mass, 0.95 x Sun & Lan 2004's 37 W/kg" in text
    assert "| 4 | 50 | 10.1 | 4.2 | 2.1 | 6.0 / 11.0 | 500000 |" in text
    assert ("| this controller (seed 0) | 52 | 21.5 | 45 / 45 | 175 (right: 177) | 58 / 57 | "
            "9 / 10 |") in text
    assert text.count("| no command-rate cost |") == 1
    assert "at generation 20" in text and "for 60 s" in text
    assert "| 0 | 300.0 | 0.100 | 0.0 | 0.050 | 0.0100 | 12 / 25 | 0.3 / - |" in text
    assert dataclasses.asdict(flight(0))["tilt_p95_deg"] == 25.0


def test_a_run_without_the_ablation_says_so_and_names_its_arms():
    r = fixture()
    r["ablation"] = {}
    text = "\n".join(markdown(r, Path("."), {}, 3000.0))
    assert "Not run in this report" in text
    assert all(name in text for name in d.ABLATION)
    assert "| arm |" not in text


def test_the_ablation_reading_names_what_moved_beyond_its_ratio_and_floor():
    base = [dataclasses.replace(flight(0), command_rate_rms=0.202, heading_rate=1.7),
            flight(0, rmse=0.203)]
    spins = [dataclasses.replace(base[0], heading_rate=27.9), flight(0, rmse=0.487)]
    text = ablation_reading("no turn cost", spins, base, 60.0)
    assert text == ("The turn cost: buys altitude RMS in the wind (0.203 with it, 0.487 "
                    "without); heading rate (1.7 with it, 27.9 without).")
    falls = [base[0], flight(0, airtime=22.5, rmse=3.0)]
    assert ablation_reading("no wide altitude term", falls, base, 60.0) == (
        "The wide altitude term: buys staying up in the wind (without it the flyer falls at "
        "22.5 s).")  # a fall: its part flight's figures are not read
    smoother = [dataclasses.replace(base[0], command_rate_rms=0.127), flight(0, rmse=0.167)]
    assert ablation_reading("no command-rate cost", smoother, base, 60.0) == (
        "The command-rate cost: no gain shown at this seed; costs command change per step "
        "(0.202 with it, 0.127 without).")  # 0.203 -> 0.167 m in the wind: within 1.5 x
    near = [dataclasses.replace(base[0], tilt_mean_deg=13.9), flight(0, rmse=0.21)]
    assert ablation_reading("no turn cost", near, base, 60.0) == \
        "The turn cost: no gain shown at this seed."  # 12 -> 13.9 deg: within the 2 deg floor


def test_the_section_reads_each_ablation_arm():
    text = "\n".join(markdown(fixture(), Path("."), {}, 3000.0))
    assert all(f"- The {name.removeprefix('no ')}: no gain shown at this seed." in text
               for name in d.ABLATION)  # the fixture's arms fly as the preset
    assert ("a floor (altitude RMS in still air 0.02 m, altitude RMS in the wind 0.02 m, command "
            "change per step 0.005, commands at a limit 0.01, heading rate 0.5 rad/s, tilt 2 deg)"
            ) in text  # the floors the reading applies (READ_MEASURES), as it applies them


def test_the_wing_motion_is_read_against_the_published_range_of_each_figure():
    text = "\n".join(markdown(fixture(), Path("."), {}, 3000.0))
    # the fixture: 21.5 Hz, flaps 45 / 45 deg, lead 175 deg, attack 58 / 57 and 9 / 10 deg
    assert "beat frequency 21.5 Hz (published 26.5-41.5 Hz: 5.0 Hz below)" in text
    assert "fore flap amplitude 45 deg (published 40-43 deg: 2 deg above)" in text
    assert "hind flap amplitude 45 deg (published 45-47 deg: within it)" in text
    assert "hind lead 175 deg (published 22-180 deg: within it)" in text
    assert "mid-downstroke 58 deg (published 52 deg: 6 deg above); the hind wing's 57 deg" in text
    assert "mid-upstroke 9 deg (published 8 deg: 1 deg above); the hind wing's 10 deg" in text


def test_the_wing_reading_wraps_the_phase_and_names_what_it_could_not_measure():
    from tombo_experiments.dragonfly_text import wing_reading
    wm = {**fixture()["wing"], "hind_lead_deg": -175.0, "frequency_hz": 26.46,
          "attack_up_deg": {"fore_left": float("nan"), "hind_left": 8.4}}
    text = wing_reading(wm)
    assert "hind lead 185 deg (published 22-180 deg: 5 deg above)" in text  # -175 = 185 mod 360
    assert "beat frequency 26.5 Hz (published 26.5-41.5 Hz: within it)" in text  # as shown
    assert "mid-upstroke not measured (published 8 deg)" in text
    assert "the hind wing's 8 deg (published 8 deg: the same)" in text


def test_the_ablation_reading_counts_a_fall_of_the_preset_against_the_term():
    base = [flight(0), flight(0, airtime=40.0, rmse=2.0)]
    holds = [flight(0), flight(0, rmse=0.2)]
    assert ablation_reading("no turn cost", holds, base, 60.0) == (
        "The turn cost: no gain shown at this seed; costs staying up in the wind (the preset "
        "falls at 40.0 s, without the term it stays up).")


def test_the_timing_names_the_trainings_core_count_or_says_it_was_not_recorded():
    r = fixture()
    text = "\n".join(markdown(r, Path("."), {}, 3000.0))
    assert "trainings' own were not recorded" in text  # the fixture records none
    r["main"]["trained"] = [dataclasses.replace(k, cores=2) for k in r["main"]["trained"]]
    text = "\n".join(markdown(r, Path("."), {}, 3000.0))
    assert "every thread) on 2 cores." in text and "not recorded" not in text


def test_the_section_counts_an_offset_filters_inputs():
    """A preset with network.offset_filter reads three inputs more (tombo.observations'
    SLOW_NAMES): the section names and counts them."""
    r = fixture()
    plain = "\n".join(markdown(r, Path("."), {}, 3000.0))
    preset = cfg.load(preset="dragonfly", overrides={"network.observations": "airspeed_station",
                                                     "network.offset_filter": 2.0})
    text = "\n".join(markdown({**r, "preset": preset}, Path("."), {}, 3000.0))
    assert "21 inputs: " in text and "slow_altitude_error" in text  # 18 + 3
    assert "slow_altitude_error" not in plain
