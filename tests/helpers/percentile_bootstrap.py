"""An independent percentile bootstrap of a difference of means (SciPy's), for the tests of
worker.replicates and of the studies' summaries."""

from __future__ import annotations

from typing import Any

import numpy as np
from scipy import stats


def scipy_interval(
    values: Any, reference: Any, *, resamples: int, seed: int, confidence: float = 0.95
) -> tuple[float, float]:
    """SciPy's percentile bootstrap interval of mean(values) − mean(reference): independent
    resamples of each sample (``paired=False``), every resample drawn at once (``batch=None``)
    from ``numpy.random.default_rng(seed)``, the interval the (1 ∓ confidence)/2 quantiles of
    the resampled differences. Each sample needs two values at least (SciPy's condition)."""
    result = stats.bootstrap(
        (np.asarray(values, dtype=float), np.asarray(reference, dtype=float)),
        lambda x, y, axis: np.mean(x, axis=axis) - np.mean(y, axis=axis),
        n_resamples=resamples,
        confidence_level=confidence,
        method="percentile",
        vectorized=True,
        paired=False,
        rng=np.random.default_rng(seed),
    )
    interval = result.confidence_interval
    return float(interval.low), float(interval.high)
