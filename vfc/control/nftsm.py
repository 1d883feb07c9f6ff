"""The nonsingular fast terminal sliding surface shared by the position and attitude loops.

s = e' + alpha e + lambda(e)      (paper, eq. for s_{1,i} and s_{2,i})
lambda(e) = beta sig(e)^(m/n)                 for |e| >= e_s
          = k1 e + k2 e^2 sgn(e)              for |e| <  e_s
k1 = (2 - m/n) e_s^(m/n - 1),  k2 = (m/n - 1) e_s^(m/n - 2)   (as printed: C1 only when beta = 1)
The `scaled` form multiplies k1, k2 by beta, which makes lambda continuous and C1 at e_s for every beta
(PAPER-NOTES 1). Odd roots of negative numbers are sign(x) |x|^p (PAPER-NOTES 2).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from vfc.choices import LambdaForm
from vfc.core.layout import AX_ALPHA, AX_BETA, AX_ES, AX_GAMMA, AX_K1, AX_K2, AX_MU, AX_P, AX_XI, Packed
from vfc.jit import jit


def sig(x: float, p: float) -> float:
    """sign(x) |x|^p: the real odd root the paper means by x^(m/n) and s^mu (PAPER-NOTES 2)."""
    if x >= 0.0:
        return x**p
    return -((-x) ** p)


def sat_unit(x: float, width: float) -> float:
    """sgn(x) when width == 0, else the boundary layer sat(x / width) (PAPER-NOTES 13)."""
    if width <= 0.0:
        return 1.0 if x > 0.0 else -1.0 if x < 0.0 else 0.0
    y = x / width
    return 1.0 if y > 1.0 else -1.0 if y < -1.0 else y


@dataclass(frozen=True, slots=True)
class Lambda:
    """lambda(e) and its slope for one axis, with k1, k2 computed once."""

    beta: float
    p: float  # m / n
    es: float
    k1: float
    k2: float

    @classmethod
    def make(cls, beta: float, m: int, n: int, es: float, form: LambdaForm) -> Lambda:
        """form 'paper': k1, k2 as printed; 'scaled': k1, k2 times beta (PAPER-NOTES 1)."""
        p = m / n
        k1 = (2.0 - p) * es ** (p - 1.0)
        k2 = (p - 1.0) * es ** (p - 2.0)
        if form == LambdaForm.SCALED:
            k1, k2 = beta * k1, beta * k2
        elif form != LambdaForm.PAPER:
            raise ValueError(f"lambda form {form!r}: allowed 'paper' or 'scaled'")
        return cls(beta, p, es, k1, k2)

    def value(self, e: float) -> float:
        """lambda(e)."""
        a = abs(e)
        if a >= self.es:
            return self.beta * math.copysign(a**self.p, e)
        return self.k1 * e + self.k2 * e * a

    def slope(self, e: float) -> float:
        """d lambda / d e, bounded everywhere (nonsingular): lambda'(e) e' is the paper's lambda-dot."""
        a = abs(e)
        if a >= self.es:
            return self.beta * self.p * a ** (self.p - 1.0)
        return self.k1 + 2.0 * self.k2 * a


def surface(e: float, de: float, alpha: float, lam: Lambda) -> float:
    """s = e' + alpha e + lambda(e) (paper, s_{1,i} / s_{2,i})."""
    return de + alpha * e + lam.value(e)


def reaching_law(
    e: float, de: float, s: float, alpha: float, gamma: float, xi: float, mu: float, lam: Lambda
) -> float:
    """The part of u_{1,i} that shapes s: -gamma s - xi sig(s)^mu - alpha e' - lambda-dot(e).

    The caller adds the feed-forward (P_d'' - f - d_hat) of the paper's control law.
    """
    return -gamma * s - xi * sig(s, mu) - alpha * de - lam.slope(e) * de


@dataclass(frozen=True, slots=True)
class Axis(Packed):
    """All gains of one NFTSM axis (Table 2 row plus lambda constants, flat for the fused `nftsm`)."""

    alpha: float
    gamma: float
    xi: float
    mu: float
    r: float  # adaptation gain of d_hat' = r s
    beta: float  # lambda's beta, and below its m/n, e_s, k1, k2 (Lambda.make)
    p: float
    es: float
    k1: float
    k2: float

    @property
    def lam(self) -> Lambda:
        return Lambda(self.beta, self.p, self.es, self.k1, self.k2)

    @classmethod
    def make(
        cls,
        alpha: float,
        beta: float,
        gamma: float,
        xi: float,
        r: float,
        m: int,
        n: int,
        mu: float,
        es: float,
        form: LambdaForm,
    ) -> Axis:
        lam = Lambda.make(beta, m, n, es, form)
        return cls(alpha, gamma, xi, mu, r, lam.beta, lam.p, lam.es, lam.k1, lam.k2)


@jit
def nftsm(e: float, de: float, g, o: int) -> tuple[float, float]:
    """(s, v) for one axis in one pass: s = surface(e, de), v = reaching_law(e, de, s) of this module.

    g[o:o + AXIS_SIZE] is the axis's packed Axis block. The compiled form of `surface` + `reaching_law`
    (same arithmetic, one |e|^p for both lambda and its slope); tests check the two agree.
    """
    alpha = g[o + AX_ALPHA]
    es = g[o + AX_ES]
    p = g[o + AX_P]
    k1 = g[o + AX_K1]
    k2 = g[o + AX_K2]
    if e >= 0.0:
        if e >= es:
            pe = g[o + AX_BETA] * e**p
            lv, dl = pe, p * pe / e
        else:
            lv, dl = (k1 + k2 * e) * e, k1 + 2.0 * k2 * e
    elif -e >= es:
        pe = g[o + AX_BETA] * (-e) ** p
        lv, dl = -pe, -p * pe / e
    else:
        lv, dl = (k1 - k2 * e) * e, k1 - 2.0 * k2 * e
    s = de + alpha * e + lv
    gamma, xi, mu = g[o + AX_GAMMA], g[o + AX_XI], g[o + AX_MU]
    if s >= 0.0:
        return s, -gamma * s - xi * s**mu - (alpha + dl) * de
    return s, -gamma * s + xi * (-s) ** mu - (alpha + dl) * de
