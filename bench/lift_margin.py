"""How much the dragonfly can climb and sink: its reserve against vertical wind.

    .venv/bin/python bench/lift_margin.py

Prints ``tombo.report.beyond.lift_reserve()``, the measurement that section 7 of REPORT.md
("Why: the dragonfly has no lift to spare") quotes: from 100 m in still air, constant commands
on every wing; the vertical speed between 0.5 and 1 s and the uprightness at 1 s at the top of
the strokes (40 Hz, 1.2 rad) for several twists; the sink speed without strokes; the climb of
the robust preset's trim (35 Hz, 1.05 rad, 1.2 rad). Set beside the vertical turbulence of the
wind test (moderate Dryden: sigma_w = 1.54 m/s, about 5 s at 2 m/s), these bound what any
controller can hold.
"""

from tombo.report.beyond import lift_reserve


def main() -> None:
    r = lift_reserve()
    print(f"top strokes: {r['frequency']:g} Hz, 1.2 rad")
    for c in r["climb"]:
        print(f"  twist {c['twist']:4.2f} rad: climb {c['climb_m_s']:+.2f} m/s, "
              f"up . z {c['up_dot']:.2f} at 1 s")
    print(f"no strokes: sinks at {r['sink_m_s']:.2f} m/s")
    print(f"trim (35 Hz, 1.05 rad, 1.2 rad): climbs at {r['trim_climb_m_s']:+.2f} m/s")


if __name__ == "__main__":
    main()
