#!/usr/bin/env python3
"""recording_numpy.py FILE: a `hypercube record` file reads with numpy as it is, the two ways
docs/recording.md gives: numpy.loadtxt(delimiter=",", skiprows=1) (comment lines, the metadata
and the end line, are skipped by their '#') and numpy.genfromtxt(delimiter=",", names=True).
Both give every data row and column, with the same values as a plain text split."""
import sys

import numpy as np

path = sys.argv[1]
lines = open(path).read().splitlines()
header = lines[0].split(",")
rows = [l.split(",") for l in lines[1:] if not l.startswith("#")]
assert rows, "no frames"

a = np.loadtxt(path, delimiter=",", skiprows=1)
assert a.shape == (len(rows), len(header)), (a.shape, len(rows), len(header))
g = np.genfromtxt(path, delimiter=",", names=True)
assert g.dtype.names == tuple(header), g.dtype.names
assert len(g) == len(rows)
for j, name in enumerate(header):
    col = np.array([float(r[j]) for r in rows])
    assert np.array_equal(a[:, j], col), name
    assert np.array_equal(g[name], col), name
# Integer fields (the board's Q2.29 sums, micrometres, counters) are exact in float64.
assert np.array_equal(g["frame_index"], np.arange(len(rows)))
print(f"{path}: numpy.loadtxt {a.shape}, genfromtxt {len(g)} rows x {len(g.dtype.names)} named"
      " columns, equal to the text")
