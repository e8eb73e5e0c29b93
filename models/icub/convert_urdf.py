#!/usr/bin/env python3
"""Derive locoman's mesh-free iCub model from the upstream icub-models URDF.

Usage: convert_urdf.py UPSTREAM_MODEL_URDF OUTPUT_URDF

What it changes (and nothing else):
  * every <visual>/<collision> mesh element is removed;
  * each physical link (a link with <inertial>) gets one primitive shape, used both as visual and collision:
      - l_foot / r_foot: a 0.195 x 0.095 x 0.020 m box whose bottom face lies 10.5 mm below the l_sole / r_sole
        frame, centred 0.0315 m forward and 0.004 m inwards-to-outwards as measured on the upstream sole mesh
        (SUMMARY.md), so the box sole matches the real footprint;
      - l_hand / r_hand: a 0.10 x 0.06 x 0.025 m box along the hand axis (l_hand -> l_hand_dh_frame);
      - head: a sphere of radius 0.085 m centred at the head IMU frame;
      - root_link (pelvis) and chest: boxes aligned with the root frame;
      - every other link: a cylinder along its longest bone (link origin -> origin of a child joint that leads to
        another physical link) with a radius chosen by limb, or a small sphere when it has no bone longer than 2 cm.
    URDF has no capsule primitive (urdfdom 3.1, Debian 12, reads box, cylinder and sphere), hence cylinders.
  * masses, inertias, joints, limits, frames and the <sensor>/<gazebo> extension elements are kept verbatim.
Only the Python standard library is used, so the model can be regenerated on any machine.
"""
import math
import sys
import xml.etree.ElementTree as ET


def rpy_to_matrix(r, p, y):
    cr, sr, cp, sp, cy, sy = math.cos(r), math.sin(r), math.cos(p), math.sin(p), math.cos(y), math.sin(y)
    # URDF: R = Rz(yaw) * Ry(pitch) * Rx(roll)
    return [[cy * cp, cy * sp * sr - sy * cr, cy * sp * cr + sy * sr],
            [sy * cp, sy * sp * sr + cy * cr, sy * sp * cr - cy * sr],
            [-sp, cp * sr, cp * cr]]


def matrix_to_rpy(m):
    pitch = math.atan2(-m[2][0], math.hypot(m[0][0], m[1][0]))
    if abs(math.cos(pitch)) < 1e-9:  # gimbal lock: put everything in yaw
        return 0.0, pitch, math.atan2(-m[0][1], m[1][1])
    return math.atan2(m[2][1], m[2][2]), pitch, math.atan2(m[1][0], m[0][0])


def matmul(a, b):
    return [[sum(a[i][k] * b[k][j] for k in range(3)) for j in range(3)] for i in range(3)]


def matvec(a, v):
    return [sum(a[i][k] * v[k] for k in range(3)) for i in range(3)]


def transpose(a):
    return [[a[j][i] for j in range(3)] for i in range(3)]


class Pose:
    def __init__(self, rot=None, pos=None):
        self.rot = rot or [[1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, 1.0]]
        self.pos = pos or [0.0, 0.0, 0.0]

    def __mul__(self, other):
        return Pose(matmul(self.rot, other.rot), [a + b for a, b in zip(matvec(self.rot, other.pos), self.pos)])

    def inverse(self):
        rt = transpose(self.rot)
        return Pose(rt, [-x for x in matvec(rt, self.pos)])

    def apply(self, p):
        return [a + b for a, b in zip(matvec(self.rot, p), self.pos)]


def origin_pose(elem):
    o = elem.find("origin")
    if o is None:
        return Pose()
    xyz = [float(v) for v in o.get("xyz", "0 0 0").split()]
    rpy = [float(v) for v in o.get("rpy", "0 0 0").split()]
    return Pose(rpy_to_matrix(*rpy), xyz)


def fmt(v):
    return " ".join("%.9g" % x for x in v)


def rotation_aligning_z(axis):
    """A rotation whose z axis is `axis` (unit)."""
    z = axis
    helper = [1.0, 0.0, 0.0] if abs(z[0]) < 0.9 else [0.0, 1.0, 0.0]
    x = [helper[1] * z[2] - helper[2] * z[1], helper[2] * z[0] - helper[0] * z[2], helper[0] * z[1] - helper[1] * z[0]]
    n = math.sqrt(sum(c * c for c in x))
    x = [c / n for c in x]
    y = [z[1] * x[2] - z[2] * x[1], z[2] * x[0] - z[0] * x[2], z[0] * x[1] - z[1] * x[0]]
    return [[x[0], y[0], z[0]], [x[1], y[1], z[1]], [x[2], y[2], z[2]]]


def rotation_aligning_x(axis):
    """A rotation whose x axis is `axis` (unit)."""
    r = rotation_aligning_z(axis)  # columns x, y, z with z = axis
    # permute columns (y, z, x) -> new x = axis: [z, x, y] keeps right-handedness
    return [[r[i][2], r[i][0], r[i][1]] for i in range(3)]


def limb_radius(name):
    table = [("hip", 0.040), ("upper_leg", 0.040), ("lower_leg", 0.035), ("ankle", 0.030),
             ("torso", 0.040), ("neck", 0.025), ("shoulder", 0.030), ("upper_arm", 0.030), ("elbow", 0.028),
             ("forearm", 0.025), ("wrist", 0.020)]
    for key, r in table:
        if key in name:
            return r
    return 0.03


def add_shape(link, pose, geometry_tag, attrs, color):
    for tag in ("visual", "collision"):
        e = ET.SubElement(link, tag)
        rpy = matrix_to_rpy(pose.rot)
        ET.SubElement(e, "origin", {"xyz": fmt(pose.pos), "rpy": fmt(rpy)})
        g = ET.SubElement(e, "geometry")
        ET.SubElement(g, geometry_tag, attrs)
        if tag == "visual":
            m = ET.SubElement(e, "material", {"name": link.get("name") + "_color"})
            ET.SubElement(m, "color", {"rgba": color})


def main(src, dst):
    tree = ET.parse(src)
    robot = tree.getroot()
    links = {l.get("name"): l for l in robot.findall("link")}
    joints = robot.findall("joint")
    parent_of = {}
    children = {name: [] for name in links}
    for j in joints:
        p, c = j.find("parent").get("link"), j.find("child").get("link")
        parent_of[c] = (p, j)
        children[p].append((c, j))
    physical = {n for n, l in links.items() if l.find("inertial") is not None}
    root = [n for n in links if n not in parent_of][0]

    # Poses of every link in the root frame at q = 0.
    root_T = {root: Pose()}
    order = [root]
    for name in order:
        for c, j in children[name]:
            root_T[c] = root_T[name] * origin_pose(j)
            order.append(c)

    def leads_to_physical(name):
        return name in physical or any(leads_to_physical(c) for c, _ in children[name])

    # Remove meshes.
    removed = 0
    for l in links.values():
        for tag in ("visual", "collision"):
            for e in l.findall(tag):
                l.remove(e)
                removed += 1

    for name in sorted(physical):
        link = links[name]
        link_T_root = root_T[name].inverse()
        color = "0.7 0.7 0.7 1" if not name.startswith(("l_", "r_")) else ("0.64 0.14 0.11 1" if "foot" in name else "0.5 0.5 0.6 1")
        if name in ("l_foot", "r_foot"):
            side = 1.0 if name == "l_foot" else -1.0
            sole = name[0] + "_sole"
            size = [0.195, 0.095, 0.020]
            sole_centre = [0.0315, side * 0.004, -0.0105 + size[2] / 2.0]  # bottom face 10.5 mm below the sole
            link_T_sole = link_T_root * root_T[sole]
            add_shape(link, Pose(link_T_sole.rot, link_T_sole.apply(sole_centre)), "box", {"size": fmt(size)}, color)
        elif name in ("l_hand", "r_hand"):
            dh = name + "_dh_frame"
            a = (link_T_root * root_T[dh]).pos
            n = math.sqrt(sum(c * c for c in a))
            axis = [c / n for c in a]
            centre = [c * 0.05 / n * 0.6 for c in a]
            add_shape(link, Pose(rotation_aligning_x(axis), centre), "box", {"size": "0.10 0.06 0.025"}, color)
        elif name == "head":
            centre = (link_T_root * root_T["imu_frame"]).pos
            add_shape(link, Pose(None, centre), "sphere", {"radius": "0.085"}, color)
        elif name == "root_link":
            add_shape(link, Pose(link_T_root.rot, link_T_root.apply([0.0, 0.0, -0.04])), "box", {"size": "0.10 0.18 0.12"}, color)
        elif name == "chest":
            neck = [c for c, j in children["chest"] if j.get("type") != "fixed" and c.startswith("neck")][0]
            top = root_T[neck].pos
            bottom = root_T["chest"].pos
            centre_root = [(a + b) / 2.0 for a, b in zip(top, bottom)]
            height = abs(top[2] - bottom[2])
            add_shape(link, Pose(link_T_root.rot, link_T_root.apply(centre_root)), "box",
                      {"size": fmt([0.12, 0.20, height])}, color)
        else:
            best = None
            for c, j in children[name]:
                if not leads_to_physical(c):
                    continue
                p = origin_pose(j).pos
                length = math.sqrt(sum(x * x for x in p))
                if best is None or length > best[0]:
                    best = (length, p)
            r = limb_radius(name)
            if best is not None and best[0] > 0.02:
                length, p = best
                axis = [x / length for x in p]
                centre = [x / 2.0 for x in p]
                add_shape(link, Pose(rotation_aligning_z(axis), centre), "cylinder",
                          {"radius": "%.3f" % r, "length": "%.6f" % length}, color)
            else:
                add_shape(link, Pose(), "sphere", {"radius": "%.3f" % (0.6 * r)}, color)

    ET.indent(tree, space="  ")
    header = ("<!-- Generated by models/icub/convert_urdf.py from icub-models iCubGenova04/model.urdf "
              "(robotology/icub-models @ dca8c618, (c) Fondazione Istituto Italiano di Tecnologia, CC BY-SA 4.0).\n"
              "     Changed: mesh visuals/collisions (%d elements) replaced by primitive shapes; nothing else. "
              "This file is CC BY-SA 4.0. -->\n" % removed)
    body = ET.tostring(robot, encoding="unicode")
    with open(dst, "w", encoding="utf-8") as f:
        f.write('<?xml version="1.0" encoding="utf-8"?>\n' + header + body + "\n")
    print("wrote %s: %d links (%d physical), %d joints, %d mesh elements replaced" %
          (dst, len(links), len(physical), len(joints), removed))


if __name__ == "__main__":
    if len(sys.argv) != 3:
        sys.exit("usage: convert_urdf.py UPSTREAM_MODEL_URDF OUTPUT_URDF")
    main(sys.argv[1], sys.argv[2])
