"""Fixed-step integrators of the plant ``q'' = forward_dynamics(q, q', tau)`` with tau held."""

from __future__ import annotations

from collections.abc import Callable

from robotfb.robots.base import Array

Dynamics = Callable[[Array, Array, Array], Array]


def rk4(f: Dynamics, q: Array, v: Array, tau: Array, h: float) -> tuple[Array, Array]:
    """One classical Runge-Kutta step of size ``h`` (s); local error O(h^5)."""
    a1 = f(q, v, tau)
    v2 = v + 0.5 * h * a1
    a2 = f(q + 0.5 * h * v, v2, tau)
    v3 = v + 0.5 * h * a2
    a3 = f(q + 0.5 * h * v2, v3, tau)
    v4 = v + h * a3
    a4 = f(q + h * v3, v4, tau)
    q_new = q + (h / 6.0) * (v + 2.0 * v2 + 2.0 * v3 + v4)
    v_new = v + (h / 6.0) * (a1 + 2.0 * a2 + 2.0 * a3 + a4)
    return q_new, v_new


def euler(f: Dynamics, q: Array, v: Array, tau: Array, h: float) -> tuple[Array, Array]:
    """One semi-implicit (symplectic) Euler step of size ``h`` (s); for comparison only."""
    v_new = v + h * f(q, v, tau)
    return q + h * v_new, v_new


INTEGRATORS: dict[str, Callable[..., tuple[Array, Array]]] = {"rk4": rk4, "euler": euler}
