"""The generated C's own sine, cosine and atan2: their polynomial kernels and
reduction constants, derived here and printed by the emitter.

libm's sin/cos/atan are correctly rounded (or nearly) for every double and pay for
it (about 100 instructions for a sincos, 60 for an atan on x86-64). This library
needs them on a few bounded ranges: the task angles (|psi| < pi/2), the joint angles
given to fk, and atan2 of vectors of moderate length. So:

* sin, cos: r = a - k pi/2 with k = round(2a/pi) and pi/2 split in three parts
  (Cody-Waite: k times each of the first two parts is exact for |k| < 2^(BITS - PART)),
  then polynomials on |r| <= pi/4. Beyond |a| = REDUCE_MAX the C falls back to libm.
* atan2(y, x): |y|, |x| ordered so that t = min/max <= 1; t is moved next to one of
  the centres c = tan(j pi/12), j = 0..3, by u = (min - c max)/(max + c min), one
  division for both steps; |u| <= tan(pi/24); atan t = atan c + atan u, with a
  polynomial for atan u; then the octant is restored.

The polynomials are Chebyshev fits (near-minimax) in w = r^2 of the function less
its leading terms, e.g. sin r = r + r^3 S(w); their degrees are the smallest whose
approximation error, relative to the function's value anywhere on the interval, is
below a quarter of the scalar's unit roundoff. The rounding of the evaluation
itself is measured against libm by tests/test_trig.py.
Everything is computed with mpmath at DPS = 50 digits, a local working precision;
nothing here writes files or changes mpmath's global precision.
"""

from __future__ import annotations

from dataclasses import dataclass

import mpmath as mp

#: working precision (decimal digits) of everything here, set locally (mpmath's
#: global precision is left as it is)
DPS = 50

#: unit roundoff and significand bits of the two builds
UNIT = {"double": mp.mpf(2) ** -53, "float": mp.mpf(2) ** -24}
BITS = {"double": 53, "float": 24}
#: significand bits of the first two parts of pi/2 (k times them is exact for |k| < 2^(BITS - PART))
PART = {"double": 33, "float": 12}

#: the sin/cos polynomials are used on |r| <= pi/4 (1 + R_MARGIN), the margin for the
#: rounding of k = round(2a/pi) (float: |r| up to pi/4 (1 + 3.7e-5) measured over every
#: float); the atan polynomial on |u| <= tan(pi/24) (1 + U_MARGIN), for the rounded
#: split points
R_MARGIN = U_MARGIN = "1e-4"


@dataclass(frozen=True)
class Kernels:
    """Exact values (mpmath) of one build's constants; the emitter rounds and prints them."""
    sin: list          # sin r = r + r^3 (sin[0] + r^2 (sin[1] + ...))
    cos: list          # cos r = 1 + r^2 (cos[0] + r^2 (cos[1] + ...))
    atan: list         # atan u = u + u^3 (atan[0] + u^2 (atan[1] + ...))
    pio2: tuple        # pi/2 = pio2[0] + pio2[1] + pio2[2] (pio2[0], pio2[1] with PART bits)
    reduce_max: object  # |a| above which sin/cos fall back to libm
    centres: tuple     # tan(pi/12), tan(pi/6) rounded to the scalar (the centre 1 is exact)
    centre_atans: tuple  # atan of those rounded centres, exactly
    splits: tuple      # tan(pi/24), tan(pi/8), tan(5 pi/24): where the centre changes
    two_over_pi: object
    quarter_pi: object


def round_to(x, bits: int):
    """x rounded to ``bits`` significant bits (round to nearest)."""
    if x == 0:
        return mp.mpf(0)
    e = mp.floor(mp.log(abs(x), 2)) + 1 - bits
    return mp.nint(x / mp.mpf(2) ** e) * mp.mpf(2) ** e


def truncate_to(x, bits: int):
    """x truncated toward zero to ``bits`` significant bits."""
    e = mp.floor(mp.log(abs(x), 2)) + 1 - bits
    return mp.sign(x) * mp.floor(abs(x) / mp.mpf(2) ** e) * mp.mpf(2) ** e


def _fit(g, w_max, scale, target):
    """Near-minimax polynomial (Chebyshev interpolation, mpmath.chebyfit) of g on
    [0, w_max], of the smallest degree whose error times ``scale`` is <= target.
    Returns the coefficients in ascending powers."""
    for n in range(1, 20):
        coeffs, err = mp.chebyfit(g, [0, w_max], n, error=True)
        if err * scale > target:
            continue
        # chebyfit samples its error; check it on a finer grid, with the ends
        grid = [w_max * mp.mpf(k) / 400 for k in range(401)]
        err = max(err, max(abs(mp.polyval(coeffs, w) - g(w)) for w in grid))
        if err * scale <= target:
            return list(reversed(coeffs))
    raise ValueError("no polynomial degree reaches the target")


def kernels(scalar: str) -> Kernels:
    with mp.workdps(DPS):
        return _kernels(scalar)


def _kernels(scalar: str) -> Kernels:
    eps, bits = UNIT[scalar], BITS[scalar]
    target = eps / 4
    R = mp.pi / 4 * (1 + mp.mpf(R_MARGIN))
    U = mp.tan(mp.pi / 24) * (1 + mp.mpf(U_MARGIN))

    # In w = r^2: sin r = r + r^3 S(w), cos r = 1 + r^2 C(w), atan u = u + u^3 A(w).
    # The polynomial's error e in S (C, A) moves the result by r^3 e (r^2 e, u^3 e);
    # relative to the result (>= r sin(R)/R, >= cos R, >= u atan(U)/U) that is at
    # most e R^2 R/sin(R) (e R^2/cos R, e U^2 U/atan U).
    def S(w):
        return -mp.mpf(1) / 6 if w == 0 else (mp.sin(mp.sqrt(w)) / mp.sqrt(w) - 1) / w

    def C(w):
        return -mp.mpf(1) / 2 if w == 0 else (mp.cos(mp.sqrt(w)) - 1) / w

    def A(w):
        return -mp.mpf(1) / 3 if w == 0 else (mp.atan(mp.sqrt(w)) / mp.sqrt(w) - 1) / w
    sin = _fit(S, R ** 2, R ** 3 / mp.sin(R), target)
    cos = _fit(C, R ** 2, R ** 2 / mp.cos(R), target)
    atan = _fit(A, U ** 2, U ** 3 / mp.atan(U), target)
    half_pi = mp.pi / 2
    p1 = truncate_to(half_pi, PART[scalar])
    p2 = truncate_to(half_pi - p1, PART[scalar])
    p3 = round_to(half_pi - p1 - p2, bits)
    k_max = mp.mpf(2) ** (bits - PART[scalar])
    centres = tuple(round_to(mp.tan(j * mp.pi / 12), bits) for j in (1, 2))
    return Kernels(sin=sin, cos=cos, atan=atan, pio2=(p1, p2, p3), reduce_max=k_max / 2 * half_pi,
                   centres=centres, centre_atans=tuple(mp.atan(c) for c in centres),
                   splits=tuple(mp.tan(j * mp.pi / 24) for j in (1, 3, 5)),
                   two_over_pi=2 / mp.pi, quarter_pi=mp.pi / 4)
