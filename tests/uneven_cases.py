"""An uneven vehicle for the steady-state tests: the Manchester bogie on cones with its leading
wheelset w1 on two different tabulated cones on knife-edge rails (cheap tables, closed forms).

The left wheel of w1 is a cone of conicity GAMMA_L whose tape-circle radius is E_L larger than
r_0, the right one a cone of GAMMA_R at r_0; both on knife edges at the tape circles (a = 0.75 m).
Its right contact has 5 % lower creep coefficients than the left. The rear wheelset w2 stays on
the case's exact cones. Built as a Vehicle (the case file reads per-side wheels as profile files).
"""

from __future__ import annotations

import copy
from dataclasses import replace

import numpy as np

from railcore.case_file import case_from_mapping
from railcore.parameters import WheelRailProfiles
from railcore.profiles import Profile, TrackLayout, knife_edge_rail
from railcore.vehicle import SideCreep, SidedWheelProfiles

A = 0.75
R_0 = 0.46
GAMMA = 0.15
CREEP = {"f11": 1.06e7, "f12": 1.5e4, "f22": 0.0, "f33": 1.28e7}
LAYOUT = TrackLayout(r0=R_0, wheel_origin=A, rail_origin=A, rail_inclination=0.0)


def cone(gamma: float, e: float = 0.0, name: str = "") -> Profile:
    """A conical tread of conicity ``gamma`` whose radius is r0 + e - gamma u (z = gamma u - e)."""
    u = np.linspace(-0.06, 0.06, 241)
    return Profile("wheel", u, gamma * u - e, name=name or f"cone {gamma:g} {e * 1e3:+g} mm", source="uneven_cases")


def knife_pair(wheel: Profile, y_max: float = 0.012, n_table: int = 61) -> WheelRailProfiles:
    """``wheel`` on knife edges at the tape circles (the symmetric pair of that wheel)."""
    return WheelRailProfiles(wheel_name=wheel.name, rail_name="knife edge", wheel_path="", rail_path="",
                             layout=LAYOUT, y_max=y_max, n_table=n_table, wheel=wheel, rail=knife_edge_rail())


#: The Manchester bogie (railcore/cases/manchester_bogie.toml: benchmark vehicle 1 under a fixed
#: body) on cones, as a mapping: no S1002 table to build.
MANCHESTER_CONE_BOGIE = {
    "case": {"name": "uneven_cone_bogie", "model": "bogie", "kinematics": "exact"},
    "wheelset": {"m_w": 1813.0, "I_x_w": 1120.0, "I_y_w": 112.0, "I_z_w": 1120.0, "r_0": R_0,
                 "profile": "conical", "gamma": GAMMA, "a": A},
    "bogie": {"m_b": 2615.0, "I_x_b": 1722.0, "I_y_b": 1476.0, "I_z_b": 3067.0, "l_x_b": 1.28, "l_y_b": 1.0,
              "h_b": 0.6},
    "carbody": {"l_y_c": 1.0, "W_c": 156960.0},
    "primary": {"k_x_p": 31.391e6, "k_y_p": 3.884e6, "k_z_p": 1.22e6, "c_x_p": 15e3, "c_y_p": 2e3, "c_z_p": 4e3},
    "secondary": {"k_x_s": 160e3, "k_y_s": 160e3, "k_z_s": 430e3, "c_x_s": 0.0, "c_y_s": 32e3, "c_z_s": 20e3,
                  "h_s": 0.9},
    "contact_forces": {"saturation": "shen_hedrick_elkins", "mu": 0.3},
    "speed": {"V_min": 5.0, "V_max": 150.0},
}


def cone_bogie_case(creep=CREEP, h_p=None):
    """The Manchester bogie on exact cones (gamma 0.15, a 0.75 m) with linear creep ``creep``; it
    keeps the Manchester case's saturating [contact_forces], which the linearization must not use."""
    tables = copy.deepcopy(MANCHESTER_CONE_BOGIE)
    tables["creep"] = dict(creep)
    if h_p is not None:
        tables["primary"]["h_p"] = h_p
    return case_from_mapping(tables, "uneven_cone_bogie")


def with_sided_wheelset(case, j: int, left: Profile, right: Profile, right_creep_factor: float = 1.0):
    """``case`` with wheelset w<j> on ``left`` / ``right`` knife-edge pairs (its right contact's creep
    coefficients scaled by ``right_creep_factor``)."""
    v = case.vehicle
    w = v.wheelset(j)
    profile = SidedWheelProfiles(knife_pair(left), knife_pair(right))
    wheelsets = list(v.wheelsets)
    wheelsets[j - 1] = replace(w, profile=profile, a=profile.a)
    creeps = list(v.creep)
    c = creeps[j - 1].left
    right_c = replace(c, coefficients=c.coefficients.scaled(right_creep_factor))
    creeps[j - 1] = SideCreep(left=c, right=right_c)
    return replace(case, vehicle=replace(v, wheelsets=tuple(wheelsets), creep=tuple(creeps)))


def uneven_bogie(e_left: float = 0.5e-3, gamma_left: float = GAMMA, gamma_right: float = GAMMA,
                 right_creep_factor: float = 0.95, creep=CREEP):
    """The cone bogie with w1's left wheel E larger (and its own conicity), right creep 5 % lower."""
    case = cone_bogie_case(creep, h_p=R_0)
    return with_sided_wheelset(case, 1, cone(gamma_left, e_left, "left"), cone(gamma_right, 0.0, "right"),
                               right_creep_factor)
