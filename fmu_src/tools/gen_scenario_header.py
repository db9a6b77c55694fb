"""Generate a C header with the default parameters of a scenario TOML (paper_scenario.toml).

Used at build time so that the FMUs' parameter start values are exactly the scenario's numbers
(no retyping). Usage: python gen_scenario_header.py SCENARIO.toml OUT.h
"""

from __future__ import annotations

import sys
import tomllib
from pathlib import Path


def c_array(values: list[float]) -> str:
    return "{" + ", ".join(repr(float(v)) for v in values) + "}"


def header(scn: dict) -> str:
    ini, tgt, path, ctl = scn["initial"], scn["target"], scn["path"], scn["control"]
    q = list(ini["arm1_q_deg"]) + list(ini["arm2_q_deg"]) + list(ini["rw_q_deg"])
    defs = {
        "SCN_Q_START_N": str(len(q)),
        "SCN_Q_START_DEG": c_array(q),
        "SCN_BASE_POSITION": c_array(ini["base_position"]),
        "SCN_BASE_QUAT_WXYZ": c_array(ini["base_orientation_quaternion_wxyz"]),
        "SCN_TARGET_MASS": repr(float(tgt["mass"])),
        "SCN_TARGET_SIZE": c_array(tgt["size"]),
        "SCN_TARGET_CENTER": c_array(tgt["center"]),
        "SCN_TARGET_QUAT_WXYZ": c_array(tgt["orientation_quaternion_wxyz"]),
        "SCN_GRASP_POINT_ARM1": c_array(tgt["grasp_point_arm1"]),
        "SCN_GRASP_POINT_ARM2": c_array(tgt["grasp_point_arm2"]),
        "SCN_INDIVIDUAL_DURATION": repr(float(path["individual_duration"])),
        "SCN_PHASE1_DURATION": repr(float(path["phase1_duration"])),
        "SCN_PHASE2_DURATION": repr(float(path["phase2_duration"])),
        "SCN_PERIOD": repr(float(ctl["period"])),
        "SCN_KP": repr(float(ctl["kp"])),
        "SCN_KD": repr(float(ctl["kd"])),
    }
    lines = [
        "/* Generated at build time by fmu_src/tools/gen_scenario_header.py; do not edit. */",
        "#ifndef SCENARIO_DEFAULTS_H",
        "#define SCENARIO_DEFAULTS_H",
    ]
    lines += [f"#define {k} {v}" for k, v in defs.items()]
    lines.append("#endif")
    return "\n".join(lines) + "\n"


def main(argv: list[str]) -> int:
    if len(argv) != 3:
        print(__doc__, file=sys.stderr)
        return 2
    scn = tomllib.loads(Path(argv[1]).read_text())
    text = header(scn)
    out = Path(argv[2])
    if not out.exists() or out.read_text() != text:
        out.write_text(text)
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv))
