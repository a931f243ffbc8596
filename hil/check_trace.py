"""ctest check: the posix port's PWM trace in virtual time equals the table schedule exactly.

usage: check_trace.py SMA_POSIX WORKDIR   (exit 0 = every edge at its scheduled tick)
"""

import os
import subprocess
import sys

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
import smaproto


def main() -> int:
    exe, work = sys.argv[1], sys.argv[2]
    os.makedirs(work, exist_ok=True)
    worst = 0
    for channels in (9, 22):
        # Staggered duties (every hi distinct) over steps of different lengths, repeat 2.
        steps = []
        for k in range(3):
            duty = [
                ((c * 37 + k * 211) % 900) + 50 if (c + k) % 3 else 0
                for c in range(channels)
            ]
            steps.append((100 * (k + 2), duty))
        table = smaproto.build_table(channels, 100, steps, [("S", 0, 3, 2)])
        tpath = os.path.join(work, f"t{channels}.bin")
        with open(tpath, "wb") as f:
            f.write(table)
        flash = os.path.join(work, f"flash{channels}.bin")
        if os.path.exists(flash):
            os.remove(flash)
        trace = os.path.join(work, f"trace{channels}.txt")
        ticks = 2500
        subprocess.run(
            [
                exe,
                "--flash",
                flash,
                "--channels",
                str(channels),
                "--virtual-time",
                "--install",
                tpath,
                "--run",
                "0",
                "--trace",
                trace,
                "--exit-after-ticks",
                str(ticks),
            ],
            check=True,
            capture_output=True,
        )
        got = []
        with open(trace) as f:
            for line in f:
                t, c, v = (int(x) for x in line.split())
                got.append((t, c, v))
        # The run starts at tick 1 (first boundary); 2 repetitions of 900 ticks = 18 periods.
        want = smaproto.expected_edges(table, 0, 1, 18)
        want = [e for e in want if e[0] <= ticks]
        if sorted(got) != want:
            print(f"{channels} channels: trace differs from schedule")
            for a, b in zip(sorted(got), want):
                if a != b:
                    print("  first difference: got", a, "want", b)
                    break
            print(f"  got {len(got)} edges, want {len(want)}")
            return 1
        # equal lists: every edge at exactly its scheduled tick
        print(f"{channels} channels: {len(got)} edges, all at their scheduled tick")
    print(f"edge timing error: {worst} ticks")
    return 0


if __name__ == "__main__":
    sys.exit(main())
