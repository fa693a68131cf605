"""References for the compiled single wheelset's integrator, shared by its tests."""

import numpy as np

from native_model.wheelset.compiled_kernels import _rhs


def region_by_y_rhs(cw, V):
    """f(t, s) of the compiled wheelset ``cw`` at speed V (m/s) with the contact region chosen by y
    at every call: the same equations with no breakpoint logic at all, for SciPy's integrators as
    a reference that is independent of how the compiled integrator crosses the contact jumps."""
    def f(_, s):
        out = np.empty(6)
        guess = np.full(2, 0.5 * cw.params[4])
        _rhs(s, V, cw.region(s[1]), cw.reg_interval, cw.reg_flange, cw.edges, cw.origin, cw.coef, cw.params,
             guess, out)
        return out

    return f
