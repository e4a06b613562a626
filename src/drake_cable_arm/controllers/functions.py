"""The paper's scalar functions: sgn (eq. 14) and sig(x)^a = |x|^a sgn(x).

The control laws are written per joint on plain floats (all gains are diagonal, so the joints
decouple): that is what a real 1 kHz loop runs, and for two joints it is ~10x faster in Python
than NumPy on 2-vectors.
"""

import math


def sgn(x):
    """Eq. (14): 1 for x > 0, 0 for x = 0, -1 for x < 0."""
    return 1.0 if x > 0.0 else (-1.0 if x < 0.0 else 0.0)


def sig(x, a):
    """sig(x)^a = |x|^a sgn(x); sig(0)^a = 0 for every a > 0."""
    return math.copysign(abs(x) ** a, x) if x != 0.0 else 0.0
