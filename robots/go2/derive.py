#!/usr/bin/env python3
"""Derive robots/go2/ from example-robot-data 6.0.0 (PyPI), which ships the
Unitree Go2 description of unitreerobotics/unitree_ros.

    python3 -m venv venv && venv/bin/pip install example-robot-data==6.0.0
    venv/bin/python robots/go2/derive.py venv/lib/python3*/site-packages

What it does, and nothing else: copies `go2_description/urdf/go2.urdf`
with its <visual> elements removed (pbrsc reads collision geometry only)
and its `package://` mesh paths made relative (`meshes/NAME.stl`), copies
the 9 collision STLs unchanged into `meshes/`, and copies the package's
LICENSE file. Standard library only.
"""
import re
import shutil
import sys
from pathlib import Path

HERE = Path(__file__).resolve().parent
NOTE = (
    "<!-- Unitree Go2 (MPL-2.0, see LICENSE.md), from example-robot-data 6.0.0's\n"
    "     go2_description/urdf/go2.urdf: visuals removed, mesh paths made\n"
    "     relative by derive.py; everything else as shipped there. -->"
)


def main(site_packages: str) -> None:
    site = Path(site_packages)
    share = site / "cmeel.prefix/share/example-robot-data/robots/go2_description"
    urdf = (share / "urdf/go2.urdf").read_text()
    urdf = re.sub(r"\n\s*<visual>.*?</visual>", "", urdf, flags=re.S)
    urdf = urdf.replace(
        "package://example-robot-data/robots/go2_description/collisions/", "meshes/"
    )
    assert "package://" not in urdf and "<visual" not in urdf
    declaration, rest = urdf.split("\n", 1)
    urdf = f"{declaration}\n{NOTE}\n{rest}"
    (HERE / "go2.urdf").write_text(urdf)
    meshes = HERE / "meshes"
    meshes.mkdir(exist_ok=True)
    for stl in sorted((share / "collisions").glob("*.stl")):
        shutil.copyfile(stl, meshes / stl.name)
    licence = site / "example_robot_data-6.0.0.dist-info/licenses/LICENSE"
    shutil.copyfile(licence, HERE / "LICENSE")


if __name__ == "__main__":
    main(sys.argv[1])
