"""The resampling schemes against the Kalman posterior of a linear-Gaussian model.

A 1-D random walk x' = x + w, y = x + v (w ~ N(0, q), v ~ N(0, r)) is filtered by a
bootstrap particle filter that resamples every step with each scheme of
:mod:`wf_mujoco.sensing.resampling`, and with filterpy 2.0.0's ``residual_resample`` for
comparison. The table gives the particle mean's error in standard deviations of the
exact (Kalman) posterior: its mean size over the steps and seeds, its largest, its mean
signed towards the reading y (a scheme that over-copies the heavy particles pulls the
mean towards y), and the particle variance over the Kalman variance.

    python scripts/bench_resampling.py                # N = 16000, 100 steps, 5 seeds, r = 1
    python scripts/bench_resampling.py -N 4000 --seeds 20
"""

from __future__ import annotations

import argparse

import numpy as np
from filterpy.monte_carlo import resampling as filterpy_resampling

from wf_mujoco.sensing.resampling import RESAMPLERS


def filterpy_residual(weights, rng: np.random.Generator, size=None) -> np.ndarray:
    """filterpy 2.0.0's ``residual_resample``, its uniforms drawn from ``rng``."""
    saved = filterpy_resampling.random
    filterpy_resampling.random = rng.random
    try:
        return np.asarray(filterpy_resampling.residual_resample(np.asarray(weights)), int)
    finally:
        filterpy_resampling.random = saved


def simulate(steps: int, q: float, r: float, rng: np.random.Generator) -> np.ndarray:
    """``(steps,)`` readings y_k of the random walk started at x_0 ~ N(0, 1)."""
    x = rng.normal(0.0, 1.0) + np.cumsum(rng.normal(0.0, np.sqrt(q), steps))
    return x + rng.normal(0.0, np.sqrt(r), steps)


def kalman(ys: np.ndarray, q: float, r: float) -> tuple[np.ndarray, np.ndarray]:
    """Posterior means and standard deviations ``(steps,)`` of x_k given y_1..y_k."""
    m, p = 0.0, 1.0
    means, sds = [], []
    for y in ys:
        p += q
        k = p / (p + r)
        m, p = m + k * (y - m), (1 - k) * p
        means.append(m)
        sds.append(np.sqrt(p))
    return np.array(means), np.array(sds)


def bootstrap(ys, q, r, count, resample, rng) -> tuple[np.ndarray, np.ndarray]:
    """Weighted particle means and variances ``(steps,)`` of a bootstrap filter that
    resamples every step."""
    x = rng.normal(0.0, 1.0, count)
    means, variances = [], []
    for y in ys:
        x = x + rng.normal(0.0, np.sqrt(q), count)
        logw = -0.5 * (y - x) ** 2 / r
        w = np.exp(logw - logw.max())
        w /= w.sum()
        means.append(w @ x)
        variances.append(w @ (x - means[-1]) ** 2)
        x = x[resample(w, rng)]
    return np.array(means), np.array(variances)


def main(argv: list[str] | None = None) -> dict[str, dict[str, float]]:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("-N", type=int, default=16000, help="particles")
    parser.add_argument("--steps", type=int, default=100)
    parser.add_argument("--seeds", type=int, default=5)
    parser.add_argument("-q", type=float, default=1.0, help="process noise variance")
    parser.add_argument("-r", type=float, default=1.0, help="measurement noise variance")
    args = parser.parse_args(argv)
    table: dict[str, dict[str, float]] = {}
    schemes = {**RESAMPLERS, "filterpy residual": filterpy_residual}
    print(f"N = {args.N}, {args.steps} steps, {args.seeds} seeds, q = {args.q}, r = {args.r}")
    print(
        f"{'scheme':<18} {'mean |err| [σ]':>15} {'max |err| [σ]':>14} {'toward y [σ]':>13} "
        f"{'var / Kalman':>13}"
    )
    for name, resample in schemes.items():
        err, toward, ratio = [], [], []
        for seed in range(args.seeds):
            ys = simulate(args.steps, args.q, args.r, np.random.default_rng(seed))
            mean, sd = kalman(ys, args.q, args.r)
            pf, var = bootstrap(
                ys, args.q, args.r, args.N, resample, np.random.default_rng(seed + 1)
            )
            z = (pf - mean) / sd
            err.append(z)
            toward.append(z * np.sign(ys - mean))
            ratio.append(var / sd**2)
        err, toward, ratio = (np.concatenate(a) for a in (err, toward, ratio))
        table[name] = {
            "mean_abs_err_sd": float(np.abs(err).mean()),
            "max_abs_err_sd": float(np.abs(err).max()),
            "toward_y_sd": float(toward.mean()),
            "variance_ratio": float(ratio.mean()),
        }
        print(
            f"{name:<18} {np.abs(err).mean():>15.3f} {np.abs(err).max():>14.3f} "
            f"{toward.mean():>+13.3f} {ratio.mean():>13.3f}"
        )
    return table


if __name__ == "__main__":
    main()
