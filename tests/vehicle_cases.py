"""Vehicle case tables shared by the vehicle tests (a case file as a mapping, for case_from_mapping).

CONE_CAR: a conical car (no contact tables: quick), uneven on purpose where the reference pose stays
an equilibrium (CG offsets, one heavier frame b2, one steeper wheelset w3, the primary above the
axle), so that no term hides behind a symmetry; f12, f22 non-zero so that the spin creep terms are
exercised. CONE_BOGIE: its bogie under a fixed body. Tests deep-copy them before changing them.
"""

import copy

CONE_CAR = {
    "case": {"name": "cone_car", "model": "car", "kinematics": "exact"},
    "wheelset": {"m_w": 1500.0, "I_x_w": 800.0, "I_y_w": 100.0, "I_z_w": 850.0, "r_0": 0.45,
                 "profile": "conical", "a": 0.75, "gamma": 0.1, "w3": {"gamma": 0.15}},
    "bogie": {"m_b": 2500.0, "I_x_b": 1700.0, "I_y_b": 1500.0, "I_z_b": 3000.0, "l_x_b": 1.25, "l_y_b": 1.0,
              "h_b": 0.6, "dx_b": 0.05, "b2": {"m_b": 2700.0}},
    "carbody": {"m_c": 30000.0, "I_x_c": 5e4, "I_y_c": 2e6, "I_z_c": 1.9e6, "l_x_c": 9.5, "l_y_c": 1.1,
                "h_c": 1.8, "dx_c": 0.3},
    "primary": {"k_x_p": 30e6, "k_y_p": 4e6, "k_z_p": 1.2e6, "c_x_p": 15e3, "c_y_p": 2e3, "c_z_p": 4e3,
                "h_p": 0.5},
    "secondary": {"k_x_s": 160e3, "k_y_s": 170e3, "k_z_s": 430e3, "c_x_s": 5e3, "c_y_s": 32e3, "c_z_s": 20e3,
                  "h_s": 0.9},
    "creep": {"f11": 1e7, "f12": 1.5e3, "f22": 20.0, "f33": 1.1e7},
    "speed": {"V_min": 5.0, "V_max": 150.0},
}

CONE_BOGIE = {**copy.deepcopy(CONE_CAR), "case": {"name": "cone_bogie", "model": "bogie", "kinematics": "exact"},
              "carbody": {"l_y_c": 1.1, "W_c": 150e3}}
CONE_BOGIE["bogie"] = {k: v for k, v in CONE_BOGIE["bogie"].items() if k != "b2"}
CONE_BOGIE["wheelset"] = {k: v for k, v in CONE_BOGIE["wheelset"].items() if k != "w3"}
