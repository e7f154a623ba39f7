#!/usr/bin/env python3
"""Derive robots/g1/ (a 12-dof Unitree G1) from example-robot-data 6.0.0
(PyPI), which ships unitreerobotics/unitree_ros's g1_description.

    python3 -m venv venv && venv/bin/pip install example-robot-data==6.0.0 numpy scipy
    venv/bin/python robots/g1/derive.py venv/lib/python3*/site-packages

From `g1_description/urdf/g1_29dof_rev_1_0.urdf` it writes `g1_12dof.urdf`:
- the 3 waist and 14 arm joints become `fixed` at their zero angle (the
  default pose unitree_rl_gym holds them at: its g1_12dof.urdf fixes the
  same joints, and its g1_config trains the 12 leg joints only);
- <visual> elements removed (pbrsc reads collision geometry only);
- the foot collision (4 spheres of r 0.005 m on each ankle_roll_link) and
  the shoulder cylinders kept exactly as given;
- every collision mesh (raw CAD STLs, not convex) replaced by its convex
  hull, written as a binary STL in `meshes/` (pbrsc collides convex hulls
  of meshes anyway, so contact is unchanged; the files are ~4x smaller);
- `package://` paths made relative.
Inertias, masses, limits and joint origins are untouched. It copies the
package's LICENSE file too.
"""
import re
import shutil
import struct
import sys
from pathlib import Path

import numpy as np
from scipy.spatial import ConvexHull

HERE = Path(__file__).resolve().parent
PREFIX = "package://example-robot-data/robots/g1_description/meshes/"
NOTE = (
    "<!-- A 12-dof Unitree G1 (BSD-3-Clause, see LICENSE.md), derived by\n"
    "     derive.py from example-robot-data 6.0.0's\n"
    "     g1_description/urdf/g1_29dof_rev_1_0.urdf: waist and arm joints\n"
    "     fixed at zero, visuals removed, collision meshes replaced by their\n"
    "     convex hulls; masses, inertias, limits and origins as shipped. -->"
)


def read_stl(path: Path) -> np.ndarray:
    data = path.read_bytes()
    (count,) = struct.unpack_from("<I", data, 80)
    if 84 + 50 * count == len(data):
        tris = np.frombuffer(data, dtype=np.dtype([("n", "<3f4"), ("v", "<9f4"), ("a", "<u2")]), count=count, offset=84)
        return tris["v"].reshape(-1, 3).astype(np.float64)
    text = data.decode("ascii")
    return np.array([[float(x) for x in m.split()] for m in re.findall(r"vertex\s+([^\n]+)", text)])


def write_hull(points: np.ndarray, path: Path, name: str) -> None:
    points = np.unique(points, axis=0)
    hull = ConvexHull(points)
    centre = points[hull.vertices].mean(axis=0)
    out = bytearray(f"convex hull of {name} (pbrsc robots/g1/derive.py)".encode()[:80].ljust(80, b" "))
    out += struct.pack("<I", len(hull.simplices))
    for tri in hull.simplices:
        a, b, c = points[tri]
        n = np.cross(b - a, c - a)
        if np.dot(n, a - centre) < 0:  # outward normals, counter-clockwise
            b, c, n = c, b, -n
        n /= np.linalg.norm(n) or 1.0
        out += struct.pack("<12fH", *n, *a, *b, *c, 0)
    path.write_bytes(bytes(out))


def main(site_packages: str) -> None:
    site = Path(site_packages)
    share = site / "cmeel.prefix/share/example-robot-data/robots/g1_description"
    urdf = (share / "urdf/g1_29dof_rev_1_0.urdf").read_text()
    urdf = re.sub(r"\n\s*<visual>.*?</visual>", "", urdf, flags=re.S)

    def hold(joint: re.Match) -> str:
        text = joint.group(0)
        name = re.search(r'name="([^"]+)"', text).group(1)
        if not re.match(r"(waist|left_shoulder|right_shoulder|left_elbow|right_elbow|left_wrist|right_wrist)_", name):
            return text
        text = text.replace('type="revolute"', 'type="fixed"')
        text = re.sub(r"\n\s*<axis[^>]*/>", "", text)
        return re.sub(r"\n\s*<limit[^>]*/>", "", text)

    urdf = re.sub(r'<joint name="[^"]+" type="revolute">.*?</joint>', hold, urdf, flags=re.S)
    meshes = HERE / "meshes"
    meshes.mkdir(exist_ok=True)
    for old in meshes.glob("*.stl"):
        old.unlink()
    for stl in sorted(set(re.findall(re.escape(PREFIX) + r"([^\"]+)", urdf))):
        stem = Path(stl).stem
        write_hull(read_stl(share / "meshes" / stl), meshes / f"{stem}.stl", stl)
        urdf = urdf.replace(PREFIX + stl, f"meshes/{stem}.stl")
    assert "package://" not in urdf and "<visual" not in urdf
    assert urdf.count('type="revolute"') == 12, urdf.count('type="revolute"')
    (HERE / "g1_12dof.urdf").write_text(f"{NOTE}\n{urdf}")
    licence = site / "example_robot_data-6.0.0.dist-info/licenses/LICENSE"
    shutil.copyfile(licence, HERE / "LICENSE")


if __name__ == "__main__":
    main(sys.argv[1])
