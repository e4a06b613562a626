"""The paper's elementwise functions: sgn (eq. 14) and sig(x)^a = |x|^a sgn(x)."""

import numpy as np


def sgn(x):
    """Eq. (14): 1 for x > 0, 0 for x = 0, -1 for x < 0 (elementwise)."""
    return np.sign(x)


def sig(x, a):
    """sig(x)^a = |x|^a sgn(x), elementwise; sig(0)^a = 0 for every a > 0."""
    return np.abs(x) ** a * np.sign(x)
