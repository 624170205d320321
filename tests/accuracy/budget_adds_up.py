#!/usr/bin/env python3
"""The error budget accounts for the full simulation: for both of the paper's experiments and
both axes, the root-sum-square of the separately measured sources is within 15 % of the full
simulation's sigma (the sources are not exactly independent: tilt and the calibration model
interact, so the RSS is not expected to match exactly). Reads tools/accuracy.sh's budget JSON."""
import json
import sys

out = sys.argv[1]
ok = True
for name in ("paper_xy_table", "paper_robot"):
    with open(f"{out}/{name}.budget.json") as f:
        terms = {t["source"]: t for t in json.load(f)["terms"]}
    for axis in ("x", "y"):
        rss = terms["root-sum-square"][f"sigma_{axis}_mm"]
        full = terms["full simulation"][f"sigma_{axis}_mm"]
        rel = (rss - full) / full
        good = abs(rel) <= 0.15
        ok &= good
        print(f"{name} sigma_{axis}: rss {rss:.2f} mm, full {full:.2f} mm, {100 * rel:+.1f} %"
              f" {'ok' if good else 'MISMATCH'}")
sys.exit(0 if ok else 1)
