"""The B-spline fit's own least squares (agrnav.planning.bspline._least_squares: normal equations,
Cholesky, plain numba loops) against numpy.linalg.lstsq (LAPACK, SVD) on the fit's matrix shape: time per
solve side by side and the ratio, and the largest difference of the solutions.

    python benchmarks/bench_fit.py --segments 10 25 60
"""

from __future__ import annotations

import argparse
import timeit

import numpy as np


def fit_matrix(nseg: int, rng) -> tuple[np.ndarray, np.ndarray]:
    """The shape fit_bspline builds: one position row per knot, four weighted boundary rows."""
    n = nseg + 3
    a = np.zeros((nseg + 5, n))
    for j in range(nseg + 1):
        a[j, j:j + 3] = np.array([1.0, 4.0, 1.0]) / 6.0
    for k, j in enumerate((0, 0, nseg, nseg)):
        a[nseg + 1 + k, j:j + 3] = rng.normal(size=3) * 10.0
    return a, rng.normal(size=(nseg + 5, 3))


def main(argv=None) -> None:
    from agrnav.planning.bspline import _least_squares

    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--segments", type=int, nargs="+", default=[10, 25, 60])
    ap.add_argument("--number", type=int, default=200)
    a = ap.parse_args(argv)
    rng = np.random.default_rng(0)
    print("| segments | ours us | lstsq us | ratio | max abs difference |")
    print("|---|---|---|---|---|")
    for nseg in a.segments:
        m, b = fit_matrix(nseg, rng)
        _least_squares(m, b)  # compile
        ours = min(timeit.repeat(lambda m=m, b=b: _least_squares(m, b), number=a.number, repeat=5)) / a.number
        lib = min(timeit.repeat(lambda m=m, b=b: np.linalg.lstsq(m, b, rcond=None), number=a.number,
                                repeat=5)) / a.number
        diff = float(np.abs(_least_squares(m, b) - np.linalg.lstsq(m, b, rcond=None)[0]).max())
        print(f"| {nseg} | {ours * 1e6:.1f} | {lib * 1e6:.1f} | {ours / lib:.2f} | {diff:.1e} |")


if __name__ == "__main__":
    main()
