"""python same.py A.npz B.npz: every array of ab.py's "arrays" runs equal (np.array_equal)?"""
import sys

import numpy as np

a, b = np.load(sys.argv[1]), np.load(sys.argv[2])
assert sorted(a.files) == sorted(b.files), set(a.files) ^ set(b.files)
bad = [k for k in a.files if not np.array_equal(a[k], b[k])]
print(f"{len(a.files)} arrays compared, {len(bad)} differ", *bad[:20], sep="\n  ")
sys.exit(1 if bad else 0)
