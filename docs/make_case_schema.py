"""Generate the key tables of docs/case_files.md from railcore.case_file.SCHEMA.

SCHEMA is the single source of truth for the case-file keys; this script renders it and
replaces the text between the markers ``<!-- BEGIN SCHEMA -->`` and ``<!-- END SCHEMA -->``
in ``docs/case_files.md``; the component tables of the bogie and car cases
(railcore.case_file.VEHICLE_KEYS) go between ``<!-- BEGIN VEHICLE SCHEMA -->`` and
``<!-- END VEHICLE SCHEMA -->``.

    .venv/bin/python docs/make_case_schema.py            # rewrite docs/case_files.md
    .venv/bin/python docs/make_case_schema.py --print    # print the tables only
    .venv/bin/python docs/make_case_schema.py --check    # exit 1 if the file is out of date
"""

from __future__ import annotations

import sys
from pathlib import Path

from railcore.case_file import _CARBODY_KEYS, _REQUIRED, _REQUIRED_SECTIONS, SCHEMA, VEHICLE_KEYS, Key

DOC = Path(__file__).resolve().parent / "case_files.md"
BEGIN, END = "<!-- BEGIN SCHEMA -->", "<!-- END SCHEMA -->"
VBEGIN, VEND = "<!-- BEGIN VEHICLE SCHEMA -->", "<!-- END VEHICLE SCHEMA -->"

#: Defaults that are not a constant (None in SCHEMA), explained in words.
_DERIVED_DEFAULTS = {
    ("wheelset", "W"): "optional; default m_w g (g = 9.81 m/s^2)",
    ("wheelset", "a"): "required for `\"conical\"`; forbidden for `\"profiles\"` (from the profiles)",
    ("wheelset", "gamma"): "required for `\"conical\"`; forbidden for `\"profiles\"` (from the profiles)",
    ("material", "R_r"): "required for `\"conical\"`; forbidden for `\"profiles\"` (from the rail profile)",
    ("profiles", "rail_inclination"): "default `0.0249948` (atan(1/40))",
    ("creep", "f11"): "required without [material]; forbidden with it",
    ("creep", "f12"): "required without [material]; forbidden with it",
    ("creep", "f22"): "required without [material]; forbidden with it",
    ("creep", "f33"): "required without [material]; forbidden with it",
    ("material", "E"): "give E, or both E_w and E_r",
    ("material", "E_w"): "with E_r, if E is not given",
    ("material", "E_r"): "with E_w, if E is not given",
    ("material", "nu"): "give nu, or both nu_w and nu_r",
    ("material", "nu_w"): "with nu_r, if nu is not given",
    ("material", "nu_r"): "with nu_w, if nu is not given",
}

#: The same for the component tables of vehicle cases.
_VEHICLE_DEFAULTS = {
    ("wheelset", "a"): "required for `\"conical\"`; forbidden for `\"profiles\"`",
    ("wheelset", "gamma"): "required for `\"conical\"`; forbidden for `\"profiles\"`",
    ("wheelset", "wheel"): "profiles only; default `profiles.wheel`",
    ("primary", "h_p"): "default r_0 (the axle)",
    ("yaw_damper", "h_yd"): "default h_s",
}

#: Which components override a kind's table, per kind.
_OVERRIDES = {
    "wheelset": "`[wheelset.wJ]` (J = 1, 2 for a bogie, 1 .. 4 for a car; all keys); `[wheelset.wJ.left]`, "
                "`[wheelset.wJ.right]` (`wheel` and `hollow_*` only)",
    "bogie": "`[bogie.bK]` (K = 1 for a bogie, 1, 2 for a car)",
    "carbody": "none (one body); model `\"car\"`: `m_c` .. `dx_c`; model `\"bogie\"` (the fixed body): "
               "`l_y_c`, `W_c` only",
    "primary": "`[primary.wJ]`, `[primary.wJ.left]`, `[primary.wJ.right]` (the axleboxes)",
    "secondary": "`[secondary.bK]`, `[secondary.bK.left]`, `[secondary.bK.right]`",
    "yaw_damper": "`[yaw_damper.bK]`, `[yaw_damper.bK.left]`, `[yaw_damper.bK.right]`",
}


def _range(key: Key) -> str:
    if key.choices is not None:
        return ", ".join(f'`"{c}"`' for c in key.choices)
    if key.kind == "str":
        return "string"
    lo = "" if key.low is None else f"{key.low:g} {'<' if key.low_open else '<='} "
    hi = "" if key.high is None else f" {'<' if key.high_open else '<='} {key.high:g}"
    kind = "integer" if key.kind == "int" else "finite number"
    return f"{kind}, {lo}x{hi}" if (lo or hi) else kind


def _default(section: str, name: str, key: Key) -> str:
    if (section, name) in _DERIVED_DEFAULTS:
        return _DERIVED_DEFAULTS[(section, name)]
    if key.default is _REQUIRED:
        return "**required**"
    if isinstance(key.default, str):
        return f'default `"{key.default}"`'
    return f"default `{key.default:g}`" if isinstance(key.default, float) else f"default `{key.default}`"


def tables() -> str:
    out = []
    for section, keys in SCHEMA.items():
        need = "required table" if section in _REQUIRED_SECTIONS else "optional table"
        if section == "creep":
            need = "required unless [material] is given"
        if section == "material":
            need = "optional; replaces creep.f11..f33 (Hertz + Kalker)"
        if section == "profiles":
            need = 'required with wheelset.profile = "profiles"; forbidden with "conical"'
        if section == "contact_forces":
            need = 'optional; without it a suspended wheelset keeps the defaults of each command, see below'

        out.append(f"### [{section}] ({need})\n")
        out.append("| key | unit | required / default | allowed | meaning |")
        out.append("|---|---|---|---|---|")
        for name, key in keys.items():
            unit = key.unit or "-"
            out.append(f"| `{name}` | {unit} | {_default(section, name, key)} | {_range(key)} | {key.doc} |")
        out.append("")
    return "\n".join(out).rstrip() + "\n"


def vehicle_tables() -> str:
    out = []
    for kind, keys in VEHICLE_KEYS.items():
        need = "optional table (no yaw dampers without it)" if kind == "yaw_damper" else "required table"
        out.append(f"### [{kind}] ({need}; overrides: {_OVERRIDES[kind]})\n")
        out.append("| key | unit | required / default | allowed | meaning |")
        out.append("|---|---|---|---|---|")
        for name, key in keys.items():
            if kind == "carbody":
                models = [m for m, names in _CARBODY_KEYS.items() if name in names]
                note = "" if len(models) == 2 else f" (model `\"{models[0]}\"` only)"
            else:
                note = ""
            default = _VEHICLE_DEFAULTS.get((kind, name)) or _default(kind, name, key)
            out.append(f"| `{name}` | {key.unit or '-'} | {default} | {_range(key)} | {key.doc}{note} |")
        out.append("")
    return "\n".join(out).rstrip() + "\n"


def _between(text: str, begin: str, end: str, body: str, source: str) -> str:
    head, rest = text.split(begin, 1)
    _, tail = rest.split(end, 1)
    return f"{head}{begin}\n<!-- generated by docs/make_case_schema.py from railcore.case_file.{source}; "\
           f"do not edit by hand -->\n\n{body}\n{end}{tail}"


def render(text: str) -> str:
    text = _between(text, BEGIN, END, tables(), "SCHEMA")
    if VBEGIN in text:
        text = _between(text, VBEGIN, VEND, vehicle_tables(), "VEHICLE_KEYS")
    return text


def main(argv: list[str]) -> int:
    if "--print" in argv:
        sys.stdout.write(tables() + "\n" + vehicle_tables())
        return 0
    text = DOC.read_text(encoding="utf-8")
    new = render(text)
    if "--check" in argv:
        if new != text:
            print(f"{DOC} is out of date: run docs/make_case_schema.py", file=sys.stderr)
            return 1
        return 0
    DOC.write_text(new, encoding="utf-8")
    print("updated", DOC)
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
