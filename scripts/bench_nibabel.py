#!/usr/bin/python3
"""Times nibabel's load(...).get_fdata() on a NIfTI file, for BENCHMARKS.md.

The reference figure for respira's own reader (bench/import_mri_bench.cpp,
which also writes the 256^3 float32 .nii.gz this script reads by default and
runs this script in the same benchmark run).

Usage:
  /usr/bin/python3 scripts/bench_nibabel.py [FILE] [--repeat N] [--seconds-only]

Prints the best and median wall time of N loads (interpreter start-up and the
import of nibabel excluded; each load starts from a fresh nibabel image, so no
caching between repeats). Debian's python3-nibabel is installed for
/usr/bin/python3, hence the shebang.
"""
import argparse
import os
import statistics
import sys
import tempfile
import time

DEFAULT = os.path.join(os.environ.get("RESPIRA_BENCH_DIR", os.path.join(tempfile.gettempdir(), "respira_bench")),
                       "thorax256_v1.nii.gz")


def main() -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("file", nargs="?", default=DEFAULT)
    p.add_argument("--repeat", type=int, default=3)
    p.add_argument("--seconds-only", action="store_true",
                   help="print only the best time in seconds (used by the C++ benchmark)")
    a = p.parse_args()
    try:
        import nibabel as nib
        import numpy as np
    except ImportError as e:
        print(f"bench_nibabel: {e} (install python3-nibabel)", file=sys.stderr)
        return 2
    if not os.path.exists(a.file):
        print(f"bench_nibabel: {a.file}: no such file (run import_mri_bench first)", file=sys.stderr)
        return 2
    times = []
    total = 0.0
    for _ in range(max(1, a.repeat)):
        t0 = time.perf_counter()
        data = nib.load(a.file).get_fdata()
        times.append(time.perf_counter() - t0)
        total = float(np.sum(data[::7, ::7, ::7]))  # touch the result
        del data
    if a.seconds_only:
        print(f"{min(times):.6f}")
    else:
        print(f"nibabel {nib.__version__}, numpy {np.__version__}: load(...).get_fdata() of {a.file}")
        print(f"  best {min(times):.3f} s, median {statistics.median(times):.3f} s over {len(times)} "
              f"(checksum {total:.6g})")
    return 0


if __name__ == "__main__":
    sys.exit(main())
