"""The stop rules of the closed loop: one kernel each, codes shared by every engine.

A run ends early, with its time and cause, when the Jacobian is near singular at the reading
(``cond(J) > [stop] max_condition``), the torque is not finite, the plant's forward dynamics
failed (M not positive definite: its factorisation failed), the plant or observer state is not
finite, or a state exceeds ``[stop] state_bound``. :func:`robotfb.sim.simulate.stop_cause`
formats the message of each code. The singularity rule is evaluated where J is, in the robot
family's ``near_singular`` (:func:`robotfb.robots.linalg.singular_rule`, the one
implementation; :func:`robotfb.robots.linalg.singularity` from Python).
"""

from __future__ import annotations

import math

from robotfb.kernels import kernel

(
    OK,
    SINGULAR,
    NONFINITE_TAU,
    NONFINITE_PLANT,
    NONFINITE_OBS,
    DQ_BOUND,
    Q_BOUND,
    OBS_BOUND,
    MASS_NOT_PD,
) = range(9)
#: the rule names of the codes (:func:`robotfb.sim.simulate.stop_cause`)
RULES = {
    SINGULAR: "singular",
    NONFINITE_TAU: "tau",
    NONFINITE_PLANT: "plant",
    NONFINITE_OBS: "observer",
    DQ_BOUND: "dq",
    Q_BOUND: "q",
    OBS_BOUND: "observer_bound",
    MASS_NOT_PD: "mass",
}


@kernel(inline="always")
def finite(a):
    """True when every entry of ``a`` is finite."""
    for i in range(a.size):
        if not math.isfinite(a[i]):
            return False
    return True


@kernel(inline="always")
def check_state(q, v, st, bound, info):
    """The rules after a plant step, in this order: non-finite q or q', non-finite observer
    state, |q'| then |q| then |observer state| beyond ``bound``. Returns OK or the code
    (``info[0]`` = the largest observer state for OBS_BOUND)."""
    for i in range(q.size):
        if not (math.isfinite(q[i]) and math.isfinite(v[i])):
            return NONFINITE_PLANT
    peak = 0.0
    for i in range(st.size):
        if not math.isfinite(st[i]):
            return NONFINITE_OBS
        peak = max(peak, abs(st[i]))
    vmax = 0.0
    qmax = 0.0
    for i in range(q.size):
        vmax = max(vmax, abs(v[i]))
        qmax = max(qmax, abs(q[i]))
    if vmax > bound:
        return DQ_BOUND
    if qmax > bound:
        return Q_BOUND
    if peak > bound:
        info[0] = peak
        return OBS_BOUND
    return OK
