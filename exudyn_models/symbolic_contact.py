"""The wheel-rail contact law of :mod:`exudyn_models.wheelset` as an Exudyn *symbolic* user function.

``build_wheelset(..., user_functions="symbolic")`` gives the contact ``ObjectGenericODE2`` a
``forceUserFunction`` recorded here from ``exudyn.symbolic`` (``exu.symbolic``) expressions
instead of the Python closure around
:func:`~exudyn_models.wheelset.generalized_contact_forces`. Same law, term by term (see
the module docstring of :mod:`exudyn_models.wheelset`):

* the closed-form cone / knife-edge contact of
  :func:`railcore.geometry.cone_knife_edge.cone_rail_contact` (stationary point ``t`` of the
  tread distance along the rail, gap, contact point ``P = (t, s a, 0)``, normal
  ``n = -R o``), written out for the node's Tait-Bryan rotation;
* normal force ``N = max(k_n (-g) - d_n gdot, 0)`` ("linear") or
  ``max(k_h (-g)^1.5 - d_n gdot, 0)`` ("hertz") while ``g < 0``;
* creepages from the material-point velocity ``v_P = v_G + omega x (P - G)`` relative to the
  rail moving at ``-V e_x``; Kalker's linear law with the case's frozen coefficients and the
  contact wrench: the per-contact law of :mod:`railcore.contact_law`, which a symbolic function
  cannot call, so it is written out here and held to that law entry by entry
  (``tests/test_contact_law.py``: the creepages, F_x, F_y, M_z and the six wrench components of
  each side, recorded in :attr:`SymbolicContact.sides`, at random states);
* generalized forces ``Q = [F; G^T M]`` of the Rxyz node.

The forward speed is the named symbolic variable ``V`` (``esym.Real('V', V)``): change it
with :meth:`SymbolicContact.set_speed` (``SetValue``), no re-recording.

How the expressions are built (Exudyn 1.13.6, ``src/Linalg/Symbolic*.h``)
-------------------------------------------------------------------------
* ``CreateSymbolicUserFunction`` records ``q`` of ``ObjectGenericODE2`` with length 0, so the
  arguments are recorded by hand (``esym.Vector('q', [0.]*6)``) and the dictionary is passed
  to ``esym.UserFunction().SetUserFunctionFromDict`` (docs/references.md, Exudyn).
* An expression tree is evaluated recursively with **no common-subexpression caching**: a
  sub-expression referenced k times is evaluated k times, and indexing a vector expression
  (``v[i]``) evaluates the whole vector. A literal scalar transcription of the Python law
  (every quantity a scalar expression) expands to about 3.1 million node evaluations per
  call (7 ms, 40x slower than the Python function). The recording here therefore keeps the
  deep quantities (the contact parameter ``t``, the normal ``n``, the force ``f``) as
  *vector* expressions combined by whole-vector operations (matrix x vector, scalar x
  vector, dot products, ``NormL2``), each evaluated once per use; the side wrench is
  ``W = A (N I + F_y P) n + A F_x e_x + M_z Z n`` with ``A = [I; skew(P - G)]``, and
  ``Q = B (W_left + W_right)`` with ``B = diag(I, G^T)``. :func:`expanded_size` reports the
  resulting node count.
* Branches are ``esym.IfThenElse`` (lazy: only the taken branch is evaluated); the lifted
  wheel (``g >= 0``) multiplies the side wrench by an ``IfThenElse(g < 0, 1, 0)`` factor, and
  ``(-g)^1.5`` is taken of ``max(-g, 0)`` so the untaken branch never produces NaN.

Rounding: the arithmetic follows the Python function's formulas (same ``alpha, beta, c, D,
tau, t``, ``rho = sqrt(X_0^2 + X_2^2)``) but not its exact operation order (numpy's BLAS
matrix products use FMA; the normal here is ``R_[0,2] X_[0,2] / rho`` rather than
``R (X / rho)``), so the generalized forces agree to rounding, amplified by the gap's
cancellation (``g ~ 1e-4 m`` out of ``rho ~ 0.46 m``): about 1e-12 of max |Q|.

Not expressible symbolically: nothing of the law itself. Differences to the Python user
function are operational only: the symbolic function cannot count its calls (the model's
``params.calls`` stays 0), cannot raise Python exceptions from inside the law, and reads no
``mbs`` data.
"""

from __future__ import annotations

import math

import numpy as np

import exudyn as exu

esym = exu.symbolic

__all__ = ["SymbolicContact", "record_contact_force", "expanded_size"]

_REF_A0 = -0.5 * math.pi  # reference Tait-Bryan angle about x (axle = local z -> track y)


def _r(x):
    """esym.Real of a float (IfThenElse / max need Real arguments)."""
    return x if isinstance(x, esym.Real) else esym.Real(float(x))


class SymbolicContact:
    """A recorded symbolic contact force function of one wheelset model.

    Keep this object alive as long as the Exudyn item uses the function (it owns the
    expression trees).

    Attributes
    ----------
    V : esym.Real      named speed variable ('V'), changed by :meth:`set_speed`.
    q, q_t : esym.Vector   the recorded arguments (6 each).
    Q : esym.Vector    the generalized contact forces expression.
    user_function : esym.UserFunction or None   set by :meth:`attach`.
    """

    def __init__(self, V, q, q_t, t, item, Q, params, sides=()):
        self.V = V
        self.q = q
        self.q_t = q_t
        self.t = t
        self.itemNumber = item
        self.Q = Q
        self.params = params
        #: per side (left, right): the recorded sub-expressions of the per-contact law, by name
        #: (gap, N, n, arm, xi_x, xi_y, phi_sp, F_x, F_y, M_z, W), for the entry-by-entry test
        #: against railcore.contact_law (tests/test_contact_law.py)
        self.sides = tuple(sides)
        self.user_function = None

    def set_speed(self, V: float) -> None:
        self.V.SetValue(float(V))

    @property
    def speed(self) -> float:
        return float(self.V.Evaluate())

    def evaluate(self, q, q_t) -> np.ndarray:
        """Evaluate the recorded expression at node state (q, q_t) (sets the argument values)."""
        self.q.SetVector([float(v) for v in q])
        self.q_t.SetVector([float(v) for v in q_t])
        return np.asarray(self.Q.Evaluate(), dtype=float)

    def evaluate_sides(self, q, q_t) -> tuple[dict, dict]:
        """Every recorded per-contact quantity (:attr:`sides`) at node state (q, q_t), as floats
        or arrays, left then right."""
        self.q.SetVector([float(v) for v in q])
        self.q_t.SetVector([float(v) for v in q_t])
        out = []
        for side in self.sides:
            vals = {}
            for name, expr in side.items():
                v = expr.Evaluate()
                vals[name] = float(v) if np.ndim(v) == 0 else np.asarray(v, dtype=float)
            out.append(vals)
        return out[0], out[1]

    def attach(self, mbs, object_index) -> None:
        """Make this the ``forceUserFunction`` of the ObjectGenericODE2 ``object_index``."""
        fn_dict = {
            "functionName": "symbolic_contact_force",
            "argList": [mbs, self.t, self.itemNumber, self.q, self.q_t],
            "argTypeList": ["MainSystem", "Real", "Index", "StdVector", "StdVector"],
            "returnValue": self.Q,
            "returnType": "StdVector",
        }
        uf = esym.UserFunction()
        uf.SetUserFunctionFromDict(mbs, fn_dict, "forceUserFunction", object_index, "None")
        mbs.SetObjectParameter(object_index, "forceUserFunction", uf)
        self.user_function = uf


def record_contact_force(case, contact, V: float, k_h: float | None = None, forces=None) -> SymbolicContact:
    """Record the generalized contact forces of the wheelset node as symbolic expressions.

    Parameters as :func:`exudyn_models.wheelset.generalized_contact_forces` (``k_h`` needed
    for ``contact.law == "hertz"``; ``forces`` a ContactForceModel or None).
    """
    if forces is not None and (forces.needs_normal_loads or forces.flange is not None):
        from railcore.errors import ModelError
        raise ModelError("the symbolic contact user function has linear creep without flange only; "
                         "use user_functions='python' for saturation or a flange")
    w = case.wheelset
    cc = case.creep.coefficients
    r_0, a_half, gamma = float(w.r_0), float(w.a), float(w.profile.gamma)
    root = math.sqrt(1.0 + gamma * gamma)
    if contact.law == "hertz" and k_h is None:
        raise ValueError("record_contact_force: law 'hertz' needs k_h")
    f11, f12, f22, f33 = float(cc.f11), float(cc.f12), float(cc.f22), float(cc.f33)

    was = esym.GetRecording()
    esym.SetRecording(True)
    try:
        Vs = esym.Real("V", float(V))
        q = esym.Vector("q", [0.0] * 6)
        q_t = esym.Vector("q_t", [0.0] * 6)
        t_arg = esym.Real("t", 0.0)
        item = esym.Real("itemNumber", 0)

        q0, q1, q2, q3 = q[0], q[1], q[2], q[3]
        q4 = q[4]
        G0, G1, G2 = q0, q1, r_0 + q2
        a0 = _REF_A0 + q3
        c0, s0 = esym.cos(a0), esym.sin(a0)
        c1, s1 = esym.cos(q4), esym.sin(q4)
        # Wheelset rotation without the spin angle (the tread is a surface of revolution:
        # gap, contact point and normal do not depend on it; omega and G^T do not either):
        # R = Rx(a0) Ry(a1) @ [[1,0,0],[0,0,-1],[0,1,0]]; columns xi, eta (axle), zeta.
        #   R = [[c1, s1, 0], [s0 s1, -s0 c1, -c0], [-c0 s1, c0 c1, -s0]]; only its columns are used:
        R02 = esym.Matrix([[c1, 0.0], [s0 * s1, -c0], [-c0 * s1, -s0]])   # columns xi, zeta
        axle = esym.Vector([s1, -s0 * c1, c0 * c1])
        # angular velocity omega = G theta_t (track axes) and its skew matrix
        w3, w4, w5 = q_t[3], q_t[4], q_t[5]
        om0 = w3 + s1 * w5
        om1 = c0 * w4 + (-s0 * c1) * w5
        om2 = s0 * w4 + (c0 * c1) * w5
        om = esym.Vector([om0, om1, om2])
        Som = esym.Matrix([[0.0, -om2, om1], [om2, 0.0, -om0], [-om1, om0, 0.0]])
        vG = esym.Vector([q_t[0], q_t[1], q_t[2]])
        vG0 = q_t[0]
        # constant matrices
        P = esym.Matrix([[0.0, 0.0, 0.0], [0.0, 0.0, 1.0], [0.0, -1.0, 0.0]])   # n -> n x e_x
        I3 = esym.Matrix([[1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, 1.0]])
        Z = esym.Matrix([[0.0] * 3] * 3 + [[1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, 1.0]])  # 6x3 [0; I]
        one, zero = esym.Real(1.0), esym.Real(0.0)
        alpha = c1 * c1                      # w0^2 + w2^2 with w = R^T e_x = (c1, s1, 0)

        W_total = None
        sides = []
        for side in (1.0, -1.0):
            sa = side * a_half
            sg = side * gamma
            d0, d1, d2 = -G0, sa - G1, -G2   # rail point t = 0 minus centre (track axes)
            dd = d0 * d0 + d1 * d1 + d2 * d2
            # u = R^T d; the stationary point needs only invariants:
            # beta = u0 w0 + u2 w2 = d . e_x - u1 w1, c = u0^2 + u2^2 = |d|^2 - u1^2
            u1 = s1 * d0 + (-s0 * c1) * d1 + (c0 * c1) * d2
            beta = d0 - u1 * s1
            c = dd - u1 * u1
            k = sg * s1
            D = c - beta * beta / alpha
            tau = -k * esym.sqrt(D / (alpha * (alpha - k * k)))
            t = tau - beta / alpha
            # nearest rail point X = u + t w in wheelset axes
            X0 = c1 * d0 + (s0 * s1) * d1 + (-c0 * s1) * d2 + t * c1
            X1 = u1 + t * s1
            X2 = (-c0) * d1 + (-s0) * d2
            X02 = esym.Vector([X0, X2])
            rho = X02.NormL2()
            gap = (rho + sg * X1 - r_0 - gamma * a_half) / root
            # n = -R o,  o = (X0/rho, sg, X2/rho)/root
            n = (-1.0 / root) * (R02 * ((one / rho) * X02) + sg * axle)
            e = esym.Vector([d0 + t, d1, d2])                 # r = P - G
            vP = vG + Som * e
            gap_t = n * vP
            if contact.law == "linear":
                elastic = contact.k_n * (-gap)
            else:
                elastic = k_h * esym.pow(esym.max(-gap, zero), esym.Real(1.5))
            N = esym.max(elastic - contact.d_n * gap_t, zero)
            # creepages: xi_x = (v_P + V e_x).e_x / V, v_P_x = vG0 + (om1 e2 - om2 e1)
            vP0 = vG0 + (om1 * d2 - om2 * d1)
            xi_x = (vP0 + Vs) / Vs
            xi_y = ((P * n) * vP) / Vs
            phi_sp = (om * n) / Vs
            F_x = -f33 * xi_x
            F_y = -f11 * xi_y - f12 * phi_sp
            M_z = f12 * xi_y - f22 * phi_sp
            # A = [I; skew(e)] (6 x 3), e = (d0 + t, d1, d2)
            e0 = d0 + t
            A = esym.Matrix([[1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, 1.0],
                             [0.0, -d2, d1], [d2, 0.0, -e0], [-d1, e0, 0.0]])
            # wrench [f; e x f + M_z n], f = N n + F_x e_x + F_y (n x e_x); A e_x = (1,0,0,0,d2,-d1)
            W = ((A * (N * I3 + F_y * P) + M_z * Z) * n
                 + F_x * esym.Vector([1.0, 0.0, 0.0, 0.0, d2, -d1]))
            sides.append(dict(gap=gap, N=N, n=n, arm=e, xi_x=xi_x, xi_y=xi_y, phi_sp=phi_sp,
                              F_x=F_x, F_y=F_y, M_z=M_z, W=W))
            inside = esym.IfThenElse(gap < 0.0, one, zero)
            W = inside * W
            W_total = W if W_total is None else W_total + W
        # Q = [F; G^T M],  G^T = [[1, 0, 0], [0, c0, s0], [s1, -s0 c1, c0 c1]]
        B = esym.Matrix([[1.0, 0.0, 0.0, 0.0, 0.0, 0.0],
                         [0.0, 1.0, 0.0, 0.0, 0.0, 0.0],
                         [0.0, 0.0, 1.0, 0.0, 0.0, 0.0],
                         [0.0, 0.0, 0.0, 1.0, 0.0, 0.0],
                         [0.0, 0.0, 0.0, 0.0, c0, s0],
                         [0.0, 0.0, 0.0, s1, -s0 * c1, c0 * c1]])
        Q = B * W_total
    finally:
        esym.SetRecording(was)
    return SymbolicContact(Vs, q, q_t, t_arg, item, Q,
                           params=dict(r_0=r_0, a=a_half, gamma=gamma, law=contact.law), sides=sides)


def expanded_size(expr) -> int:
    """Length of the expression's printed (fully expanded) tree, a proxy for its evaluation cost."""
    return len(str(expr))
