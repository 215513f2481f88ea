"""The coarse-graining kernels: a windowed profile for many grains against the full one."""

from __future__ import annotations

import numpy as np


def test_the_windowed_kernel_profile_is_the_full_one() -> None:
    from analysis.fields import kernel_profile, kernel_weights

    rng = np.random.default_rng(0)
    edges = np.linspace(0.0, 1.0, 151)
    xs = np.concatenate([rng.uniform(0, 1, 1500), [0.0, 1.0, 1e-4, 0.9999]])
    for kernel, width in (("gaussian", 0.0067), ("lucy", 0.01), ("gaussian", 0.05)):
        full = kernel_weights(xs, edges, width, kernel).sum(axis=0)
        np.testing.assert_allclose(kernel_profile(xs, edges, width, kernel), full,
                                   rtol=0, atol=1e-12)  # fmt: skip
