"""Compares the torques the firmware reported (its semihosting output, on stdin or in a file)
with those of the runs it replayed, bit for bit, in f64 and in f32.

    python3 firmware/check.py RUN_FOLDER [OUTPUT]

RUN_FOLDER is the `supertwist paper --precision both` folder the firmware was built from
(SUPERTWIST_REPLAY). Exit status 0 if every reported torque has the logged torque's bits (an
f32 controller's torque is logged as the f64 of its f32, exactly). Run under `-icount
shift=0`, it also prints the instructions per controller update, and each controller's stack
per update and its size.
"""

import csv
import struct
import sys
from pathlib import Path


RUNS = ("joint1_sta", "joint2_rbf-sta", "joint1_sta-f32", "joint2_rbf-sta-f32")


def logged(folder, name, n):
    with open(Path(folder) / f"{name}.csv", newline="") as f:
        rows = csv.DictReader(f)
        return [struct.unpack("<Q", struct.pack("<d", float(r["u"])))[0]
                for _, r in zip(range(n), rows)]


def main():
    folder = sys.argv[1]
    out = open(sys.argv[2]) if len(sys.argv) > 2 else sys.stdin
    reported = {}
    ticks = {}
    memory = {}
    calibration = None
    for line in out:
        parts = line.split()
        if line.startswith("panic"):
            sys.exit(f"the firmware panicked: {line.strip()}")
        elif parts[:1] == ["calibration"]:
            calibration = int(parts[2])
        elif parts[:1] == ["ticks"]:
            ticks[parts[1]] = (int(parts[2]), int(parts[3]))
        elif parts[:1] == ["memory"]:
            memory[parts[1]] = tuple(int(x) for x in parts[2:5])
        elif len(parts) == 3 and parts[0] in RUNS:
            reported.setdefault(parts[0], []).append(int(parts[2], 16))
    if set(reported) != set(RUNS):
        sys.exit(f"expected the runs {sorted(RUNS)}, got {sorted(reported)}")
    for name, got in reported.items():
        # The count the firmware gives after its last sample: a run cut short fails here.
        if ticks.get(name, (None,))[0] != len(got):
            sys.exit(f"{name}: {len(got)} torques reported, the firmware's own count is "
                     f"{ticks.get(name, (None,))[0]}: the run did not finish")
        want = logged(folder, name, len(got))
        bad = [k for k, (a, b) in enumerate(zip(got, want)) if a != b]
        if bad:
            k = bad[0]
            a, b = (struct.unpack("<d", struct.pack("<Q", x))[0] for x in (got[k], want[k]))
            sys.exit(f"{name}: {len(bad)} of {len(got)} torques differ, the first at sample {k}: "
                     f"board {a!r}, host {b!r}")
        print(f"{name}: {len(got)} torques, every one bit for bit the host's")
    # Under `-icount shift=0` QEMU counts one nanosecond of virtual time per instruction, and
    # SysTick runs at the MPS2 boards' 25 MHz: a tick is 40 instructions. The calibration
    # loop (a million iterations of nop, subs, bne) checks it: 75 000 ticks.
    if calibration:
        per_tick = 3e6 / calibration
        print(f"calibration: {calibration} ticks for 3 000 000 instructions, {per_tick:g} a tick")
        for name, (n, t) in ticks.items():
            print(f"{name}: {t * per_tick / n:.0f} instructions per update (mean of {n})")
    for name, (stack, config, state) in memory.items():
        print(f"{name}: {stack} bytes of stack per update; the controller {config} bytes, "
              f"its state {state}")


main()
