r"""Neo-Hookean material for plane strain: the strain energy, written once, and its derivatives.

The energy per unit reference area (PHYSICS.md, "Useful identity"):

.. math::

    W(\mathbf F) = \frac G2 (I_1 - 2) - G \ln J + \frac\lambda2 (\ln J)^2,
    \qquad I_1 = \operatorname{tr}(\mathbf F^T \mathbf F),\quad J = \det \mathbf F.     \tag{W}

:meth:`NeoHookean.strain_energy` is the only place this formula is typed. Everything else is
derived from it:

* the perturbed-Lagrangian (mixed u-p) integrand :meth:`NeoHookean.mixed_energy`

  .. math::

      \tilde W(\mathbf F, p) = W(\mathbf F)\big|_{\lambda=0} + p \ln J - \frac{p^2}{2\lambda},  \tag{Wp}

  whose stationary point in ``p`` is ``p = lam ln J`` and gives back (W) exactly; the large
  bulk modulus then only enters through the ``-p^2/(2 lam)`` term, so nothing locks as
  ``lam/G -> inf``;
* first and second derivatives with respect to ``F`` (and ``p``) by :func:`invariant_derivatives`:
  the energy is evaluated on second-order forward-mode jets in the invariants ``(I1, J, p)``
  (automatic differentiation, :class:`Jet`), and the chain rule through ``I1(F)`` and ``J(F)``
  is applied in that one function.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

__all__ = ["NeoHookean", "Jet", "invariant_derivatives", "QuadratureDerivatives"]


@dataclass(frozen=True)
class NeoHookean:
    """Compressible neo-Hookean solid, energy (W); ``G`` shear modulus, ``lam`` Lamé's first
    parameter (``lam = K - 2G/3`` in the paper's lattice). Both must be finite and > 0."""

    G: float
    lam: float

    def __post_init__(self):
        for name in ("G", "lam"):
            value = getattr(self, name)
            try:
                value = float(value)
            except (TypeError, ValueError):
                raise ValueError(f"NeoHookean.{name} must be a positive finite number, got {value!r}")
            if not np.isfinite(value) or value <= 0.0:
                raise ValueError(
                    f"NeoHookean.{name} must be a positive finite number (allowed: 0 < {name} < inf), "
                    f"got {name}={value!r}")
            object.__setattr__(self, name, value)

    @staticmethod
    def strain_energy(I1, J, G, lam):
        """Eq. (W). Works on numbers, numpy arrays and :class:`Jet` s."""
        lnJ = np.log(J)
        return 0.5 * G * (I1 - 2.0) - G * lnJ + 0.5 * lam * lnJ**2

    @staticmethod
    def volumetric_strain(J):
        """The strain measure the pressure is conjugate to in (Wp): theta = ln J."""
        return np.log(J)

    @classmethod
    def mixed_energy(cls, I1, J, p, G, lam):
        """Eq. (Wp): (W) without its lam-term, plus p theta - p^2 / (2 lam), theta = ln J."""
        return (cls.strain_energy(I1, J, G, 0.0)
                + p * cls.volumetric_strain(J) - 0.5 * p * p / lam)


class Jet:
    """Second-order forward-mode jet: a value with its gradient and Hessian with respect to
    ``n`` independent scalar variables, elementwise over numpy arrays.

    ``value`` has shape S, ``grad`` (n, *S), ``hess`` (n, n, *S). Supports + - * / ** and the
    numpy ufuncs log, exp, sqrt, square, so energies written with ``np.log`` work unchanged.
    """

    __slots__ = ("value", "grad", "hess")

    def __init__(self, value, grad, hess):
        self.value, self.grad, self.hess = value, grad, hess

    @classmethod
    def variables(cls, *values):
        """Independent variables x_k = values[k] (all broadcast to one shape)."""
        values = np.broadcast_arrays(*[np.asarray(v, dtype=float) for v in values])
        n, shape = len(values), values[0].shape
        jets = []
        for k, v in enumerate(values):
            grad = np.zeros((n,) + shape)
            grad[k] = 1.0
            jets.append(cls(v.copy(), grad, np.zeros((n, n) + shape)))
        return jets

    # elementwise composition f(x) with f', f''
    def _compose(self, f, df, ddf):
        g = self.grad
        return Jet(f, df * g, df * self.hess + ddf * g[:, None] * g[None, :])

    def __add__(self, other):
        if isinstance(other, Jet):
            return Jet(self.value + other.value, self.grad + other.grad, self.hess + other.hess)
        return Jet(self.value + other, self.grad, self.hess)

    __radd__ = __add__

    def __neg__(self):
        return Jet(-self.value, -self.grad, -self.hess)

    def __sub__(self, other):
        return self + (-other)

    def __rsub__(self, other):
        return (-self) + other

    def __mul__(self, other):
        if isinstance(other, Jet):
            a, b = self, other
            outer = a.grad[:, None] * b.grad[None, :]
            return Jet(a.value * b.value, a.grad * b.value + a.value * b.grad,
                       a.hess * b.value + a.value * b.hess + outer + np.swapaxes(outer, 0, 1))
        return Jet(self.value * other, self.grad * other, self.hess * other)

    __rmul__ = __mul__

    def __pow__(self, k):
        if isinstance(k, Jet):
            return NotImplemented
        v = self.value
        return self._compose(v**k, k * v ** (k - 1), k * (k - 1) * v ** (k - 2))

    def reciprocal(self):
        v = self.value
        return self._compose(1.0 / v, -1.0 / v**2, 2.0 / v**3)

    def __truediv__(self, other):
        if isinstance(other, Jet):
            return self * other.reciprocal()
        return self * (1.0 / other)

    def __rtruediv__(self, other):
        return self.reciprocal() * other

    def log(self):
        v = self.value
        return self._compose(np.log(v), 1.0 / v, -1.0 / v**2)

    def exp(self):
        e = np.exp(self.value)
        return self._compose(e, e, e)

    def sqrt(self):
        s = np.sqrt(self.value)
        return self._compose(s, 0.5 / s, -0.25 / (s * self.value))

    _UFUNCS = {np.log: "log", np.exp: "exp", np.sqrt: "sqrt"}

    def __array_ufunc__(self, ufunc, method, *inputs, **kwargs):
        if method != "__call__" or kwargs:
            return NotImplemented
        if ufunc in self._UFUNCS and len(inputs) == 1:
            return getattr(self, self._UFUNCS[ufunc])()
        if ufunc is np.square:
            return self * self
        binary = {np.add: lambda a, b: a + b, np.subtract: lambda a, b: a - b,
                  np.multiply: lambda a, b: a * b, np.true_divide: lambda a, b: a / b,
                  np.power: lambda a, b: a**b}
        if ufunc in binary and len(inputs) == 2:
            a, b = inputs
            if isinstance(a, Jet):
                return binary[ufunc](a, b)
            # ndarray (op) Jet: route through the reflected operators
            return {np.add: lambda: b + a, np.subtract: lambda: (-b) + a,
                    np.multiply: lambda: b * a, np.true_divide: lambda: b.__rtruediv__(a),
                    np.power: lambda: NotImplemented}[ufunc]()
        if ufunc is np.negative:
            return -inputs[0]
        return NotImplemented


@dataclass
class QuadratureDerivatives:
    """psi and its derivatives at every quadrature point.

    ``psi`` (...), ``P = dpsi/dF`` (..., 4), ``A = d2psi/dF2`` (..., 4, 4) with F flattened
    as (F00, F01, F10, F11); for each extra scalar field q_k (e.g. the pressure):
    ``dq`` (k, ...) = dpsi/dq_k, ``dFdq`` (k, ..., 4) = d2psi/dF dq_k,
    ``dqdq`` (k, k, ...) = d2psi/dq_k dq_l. ``order`` 0 fills ``psi`` only, 1 adds first
    derivatives.
    """

    psi: np.ndarray
    P: np.ndarray | None = None
    A: np.ndarray | None = None
    dq: np.ndarray | None = None
    dFdq: np.ndarray | None = None
    dqdq: np.ndarray | None = None


def _invariants(F):
    I1 = np.einsum("...ij,...ij->...", F, F)
    J = F[..., 0, 0] * F[..., 1, 1] - F[..., 0, 1] * F[..., 1, 0]
    return I1, J


# d2J/dF2 for J = F00 F11 - F01 F10, flattened (F00, F01, F10, F11)
_D2J = np.array([[0, 0, 0, 1], [0, 0, -1, 0], [0, -1, 0, 0], [1, 0, 0, 0]], dtype=float)


def invariant_derivatives(psi, F, *extra, order=2):
    r"""Evaluate an integrand ``psi(I1, J, *extra)`` and its derivatives w.r.t. F (2x2) and the
    extra scalar fields, by the chain rule through the invariants:

    .. math::

        \frac{\partial\psi}{\partial F} = 2\psi_{,1} F + \psi_{,J}\operatorname{cof}F,\qquad
        \frac{\partial^2\psi}{\partial F^2} = 4\psi_{,11} F\otimes F
          + 2\psi_{,1J}(F\otimes\operatorname{cof}F + \operatorname{cof}F\otimes F)
          + \psi_{,JJ}\operatorname{cof}F\otimes\operatorname{cof}F + 2\psi_{,1}\,\mathbb I
          + \psi_{,J}\,\frac{\partial^2 J}{\partial F^2},

    with ``cof F = dJ/dF``; the partial derivatives psi_{,1}, psi_{,J}, ... come from
    :class:`Jet`. ``F`` has shape (..., 2, 2); the caller guarantees J > 0.
    """
    I1, J = _invariants(F)
    if order == 0:
        return QuadratureDerivatives(psi=np.asarray(psi(I1, J, *extra)))
    jets = Jet.variables(I1, J, *extra)
    out = psi(*jets)
    g, h = out.grad, out.hess
    Ff = F.reshape(F.shape[:-2] + (4,))
    cof = np.stack([F[..., 1, 1], -F[..., 1, 0], -F[..., 0, 1], F[..., 0, 0]], axis=-1)
    P = 2.0 * g[0][..., None] * Ff + g[1][..., None] * cof
    res = QuadratureDerivatives(psi=out.value, P=P)
    n_extra = len(extra)
    if n_extra:
        res.dq = g[2:]
    if order == 1:
        return res
    outer = lambda a, b: a[..., :, None] * b[..., None, :]
    FF, FC = outer(Ff, Ff), outer(Ff, cof)
    A = (4.0 * h[0, 0][..., None, None] * FF
         + 2.0 * h[0, 1][..., None, None] * (FC + np.swapaxes(FC, -1, -2))
         + h[1, 1][..., None, None] * outer(cof, cof)
         + 2.0 * g[0][..., None, None] * np.eye(4)
         + g[1][..., None, None] * _D2J)
    res.A = A
    if n_extra:
        res.dFdq = np.stack([2.0 * h[0, 2 + k][..., None] * Ff + h[1, 2 + k][..., None] * cof
                             for k in range(n_extra)])
        res.dqdq = h[2:, 2:]
    return res
