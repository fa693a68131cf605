"""A suspended wheelset on S1002/UIC60 with a small contact table, as a case-file mapping, for the
tests of profile cases and of their per-process reuse."""

# A small table (+-2 mm, 41 entries) keeps the tests fast and a new pair cheap; the built-in case
# uses +-10 mm, 201.
GOOD = {
    "case": {"name": "prof", "model": "suspended_wheelset"},
    "wheelset": {"m_w": 1022.0, "I_x_w": 678.0, "I_y_w": 120.0, "I_z_w": 678.0, "r_0": 0.46,
                 "W": 133400.0, "profile": "profiles"},
    "profiles": {"wheel": "MBench_S1002_v3", "rail": "MBench_UIC60_v3", "y_max": 0.002, "n_table": 41},
    "material": {"E": 210e9, "nu": 0.25},
    "primary": {"k_x_p": 0.5e6, "k_y_p": 1.0e6, "c_x_p": 0.0, "c_y_p": 0.0, "d_p": 0.62},
    "speed": {"V_min": 5.0, "V_max": 150.0},
}
