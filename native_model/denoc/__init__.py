"""DeNOC (Decoupled Natural Orthogonal Complement) dynamics of serial chains.

After S. K. Saha, "Dynamics of serial multibody systems using the decoupled
natural orthogonal complement matrices", ASME J. Appl. Mech. 66 (1999), and
H. Chaudhary & S. K. Saha, "Dynamics and Balancing of Multibody Systems",
Springer (2009), ch. 2.

Layout (Pinocchio/RBDL style): :class:`Chain` is the constant model,
:class:`ChainData` the workspace, and every algorithm is a plain function in
a module of its own name.  Conventions: world frame inertial; twist
``t_i = [omega_i; cdot_i]`` of the mass centre, wrench ``w_i = [n_i; f_i]``
about the mass centre, all in world components, SI units.  All functions are
complex-step safe in ``theta`` and ``theta_dot``.

Typical use::

    data = chain.create_data()
    forward_kinematics(chain, data, theta, theta_dot)
    I = generalized_inertia(chain, data)
    h = convective_inertia(chain, data)
    tau_g = generalized_forces(chain, data, gravity_wrenches(chain, data, g))
    qdd = forward_dynamics(chain, data, theta, theta_dot, tau, wrenches)
"""

from .chain import JOINT_TYPES, Chain, ChainData, Link
from .convective_inertia import convective_inertia, convective_inertia_matrix
from .decoupled_noc import (
    decoupled_noc,
    decoupled_noc_time_derivative,
    natural_orthogonal_complement,
    natural_orthogonal_complement_time_derivative,
)
from .extended_matrices import (
    extended_angular_velocity_matrix,
    extended_mass_matrix,
    link_gyroscopic_wrenches,
    link_mass_matrices,
)
from .forward_dynamics import forward_dynamics, solve_generalized_inertia
from .forward_kinematics import forward_kinematics, world_inertias
from .generalized_forces import (
    composite_wrenches,
    generalized_forces,
    gravity_wrenches,
    wrench_of_force_at_point,
)
from .generalized_inertia import (
    composite_mass_matrices,
    generalized_inertia,
    generalized_inertia_composite,
)
from .inverse_dynamics import inverse_dynamics
from .twist_propagation import (
    joint_motion_propagation_vector_rates,
    joint_motion_propagation_vectors,
    twist_propagation_matrices,
    twist_rate_propagation,
)
from ._spatial import rodrigues, skew

__all__ = [
    "JOINT_TYPES", "Chain", "ChainData", "Link",
    "forward_kinematics", "world_inertias",
    "twist_propagation_matrices", "joint_motion_propagation_vectors",
    "joint_motion_propagation_vector_rates", "twist_rate_propagation",
    "decoupled_noc", "natural_orthogonal_complement",
    "decoupled_noc_time_derivative", "natural_orthogonal_complement_time_derivative",
    "link_mass_matrices", "extended_mass_matrix", "extended_angular_velocity_matrix",
    "link_gyroscopic_wrenches",
    "generalized_inertia", "generalized_inertia_composite", "composite_mass_matrices",
    "convective_inertia", "convective_inertia_matrix",
    "generalized_forces", "composite_wrenches", "wrench_of_force_at_point", "gravity_wrenches",
    "inverse_dynamics", "forward_dynamics", "solve_generalized_inertia",
    "rodrigues", "skew",
]
