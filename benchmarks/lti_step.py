"""Per-call cost of :class:`twin.control.discrete.DiscreteLTI`'s two backends against block size.

Random stable single-input blocks of growing order, plus the hybrid
controller's fused linear block (thesis K(s) reference); each stepped with the
``"python"`` and ``"matvec"`` backends. Prints the cost per call [us], the
number of non-zero entries and which backend ``"auto"`` picks
(:data:`~twin.control.discrete.MATVEC_MIN_TERMS`).

    python benchmarks/lti_step.py [--calls 200000]
"""

from __future__ import annotations

import argparse
import time

import numpy as np

from twin.control.discrete import MATVEC_MIN_TERMS, DiscreteLTI, real_modal, tustin


def per_call(block: DiscreteLTI, calls: int) -> float:
    step, p = block.step, block.n_inputs
    u = (0.001,) * p
    best = float("inf")
    for _ in range(3):
        t0 = time.perf_counter()
        for _ in range(calls):
            step(*u)
        best = min(best, (time.perf_counter() - t0) / calls)
    return best * 1e6


def blocks():
    rng = np.random.default_rng(0)
    for n in (1, 2, 4, 6, 8, 10):
        a = np.diag(rng.uniform(0.5, 0.99, n))
        a[np.triu_indices(n, 1)] = rng.normal(0, 0.01, n * (n - 1) // 2)
        yield f"random {n} states, 1 in, 1 out", (a, rng.normal(size=(n, 1)), rng.normal(size=(1, n)), np.zeros((1, 1)))
    from twin.control.hinf import controller_matrices
    from twin.control.hybrid import linear_part
    from twin.control.smc import SlidingModeLaw

    continuous = linear_part(controller_matrices("thesis_corrected"), SlidingModeLaw(), 1200.6, 20.0)
    yield "hybrid linear block (thesis_corrected K)", real_modal(*tustin(*continuous, 1e-3))


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--calls", type=int, default=200000, help="calls per timing (best of 3)")
    args = ap.parse_args()
    print(f"{'block':<44} {'non-zero':>8} {'python us':>10} {'matvec us':>10}  auto (matvec above {MATVEC_MIN_TERMS})")
    for name, m in blocks():
        terms = sum(int(np.count_nonzero(x)) for x in m)
        py, mv = DiscreteLTI(*m, 1e-3, backend="python"), DiscreteLTI(*m, 1e-3, backend="matvec")
        auto = DiscreteLTI(*m, 1e-3).backend
        print(f"{name:<44} {terms:>8} {per_call(py, args.calls):>10.3f} {per_call(mv, args.calls):>10.3f}  {auto}")


if __name__ == "__main__":
    main()
