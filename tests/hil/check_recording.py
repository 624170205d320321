#!/usr/bin/env python3
"""check_recording.py FILE END MIN_FRAMES: checks a `hypercube record` file (docs/recording.md)
with the standard library only. Every line is complete (the file ends with a newline) and every
data row has one value per header column; frame_index counts up by one from 0 and t_s (the
board's clock) is on the 10 ms grid (within 20 us): every frame at the board's 100 Hz, in order, none lost;
at least MIN_FRAMES frames. END: "clean" (the last line is an end line saying clean and its frame
count is the rows'), or "killed" (no end line, or one that is not clean)."""
import sys

path, want_end, min_frames = sys.argv[1], sys.argv[2], int(sys.argv[3])
data = open(path, "rb").read().decode("ascii")
fail = lambda why: sys.exit(f"FAIL {path}: {why}")
if not data.endswith("\n"):
    fail("the last line is not complete")
lines = data.splitlines()
header = lines[0].split(",")
rows, ends = [], []
for n, line in enumerate(lines[1:], start=2):
    if line.startswith("# end:"):
        ends.append((n, line))
    elif not line.startswith("#"):
        f = line.split(",")
        if len(f) != len(header):
            fail(f"line {n} has {len(f)} fields, the header {len(header)}")
        rows.append(dict(zip(header, f)))
if len(rows) < min_frames:
    fail(f"{len(rows)} frames, expected at least {min_frames}")
for i, r in enumerate(rows):
    if int(r["frame_index"]) != i:
        fail(f"row {i} is frame {r['frame_index']}: frames lost or out of order")
    # t_s holds integer microseconds: each frame's stamp is within a few us of the slot grid's
    # 10 ms tick (seen up to 3 us with the board in another process)
    if abs(round(float(r["t_s"]) * 1e6) - 10000 * i) > 20:
        fail(f"frame {i} at t_s {r['t_s']}, expected {i / 100:.6f} (100 Hz on the board's clock)")
    if int(r["mode"]) != 1:
        fail(f"frame {i} in mode {r['mode']}, not live (1)")
if ends and ends[-1][0] != len(lines):
    fail("the end line is not the last line")
if want_end == "clean":
    if not ends or not ends[-1][1].startswith(f"# end: clean, {len(rows)} frames, 0 missing"):
        fail(f"no clean end line for {len(rows)} frames: {ends}")
elif ends and ends[-1][1].startswith("# end: clean"):
    fail(f"a killed recording ends clean: {ends[-1][1]}")
print(f"{path}: {len(rows)} frames, frame_index 0..{len(rows) - 1} at 100 Hz of the board's clock,"
      f" end: {ends[-1][1] if ends else 'none'}")
