#!/usr/bin/env python3
"""Writes assets/urdf/adroit_arm_hand.urdf from the Adroit facts in tools/data/adroit/ (CSV).

Usage: python3 tools/gen_adroit_urdf.py tools/data/adroit assets/urdf/adroit_arm_hand.urdf

The CSVs hold numbers read off the public Adroit model (kinematics, ranges, masses, actuator
gains, collision primitives); this script writes the project's own URDF from them:

* MuJoCo bodies with several joints (the arm's 6) become chains of massless links.
* Link inertias are not in the data: they are those of uniform solids filling the link's
  collision primitives with the link's mass (links without primitives: a 1 cm sphere).
* Gains (<servo> extension, see crates/vt-sim/src/urdf.rs): kp = the actuator gain; the arm
  servo is a plain PD instead of Adroit's gain-500/bias-200 servo (docs/design.md §2): kp 500,
  kd 80 N*s/m (slides) / 20 N*m*s/rad (hinges) on top of the joint damping 20, for ~critical
  damping of the ~5 kg carried mass; wrist and fingers use kp = gain, kd = 0 (their joint
  damping 0.5 / 0.05 damps them, as in Adroit). Armature as in the data.
* Efforts: arm 250 N (N*m), wrist 5 N*m, fingers 2 N*m.
* Named frames: fingertips (S_*tip sites) and the palm's grasp point, 4 cm below the palm
  centre along the palm normal (paper, approach phase), as massless links on fixed joints.
"""
import csv, math, sys

data, out = sys.argv[1], sys.argv[2]
joints = list(csv.DictReader(open(f"{data}/adroit_joints.csv")))
tips = list(csv.DictReader(open(f"{data}/adroit_fingertips.csv")))
geoms = list(csv.DictReader(open(f"{data}/adroit_collision_geoms.csv")))

def nums(s): return [float(x) for x in s.split()]

def quat_to_rpy(w, x, y, z):
    n = math.sqrt(w*w + x*x + y*y + z*z); w, x, y, z = w/n, x/n, y/n, z/n
    # URDF rpy: R = Rz(yaw) Ry(pitch) Rx(roll)
    r00 = 1 - 2*(y*y + z*z); r10 = 2*(x*y + w*z); r20 = 2*(x*z - w*y)
    r21 = 2*(y*z + w*x); r22 = 1 - 2*(x*x + y*y)
    r01 = 2*(x*y - w*z); r11 = 1 - 2*(x*x + z*z)
    pitch = math.asin(max(-1.0, min(1.0, -r20)))
    if abs(r20) < 0.999999:
        roll = math.atan2(r21, r22); yaw = math.atan2(r10, r00)
    else:
        roll = 0.0; yaw = math.atan2(-r01, r11)
    return roll, pitch, yaw

def fmt(v): return " ".join(f"{x:.9g}" for x in v)

# Collision primitives per body.
body_geoms = {}
for g in geoms:
    if g["body"] in ("world", "table", "Object") or g["geom"].startswith("V_"):
        continue
    body_geoms.setdefault(g["body"], []).append(g)

def geom_volume(g):
    a, b, c = float(g["size0"]), float(g["size1"]), float(g["size2"])
    if g["type"] == "capsule":
        return math.pi*a*a*2*b + 4/3*math.pi*a**3
    if g["type"] == "box":
        return 8*a*b*c
    raise ValueError(g["type"])

def geom_inertia(g, m):
    """Diagonal inertia about the geom centre, in the geom frame (geoms here are axis-aligned
    in their body except the wrist capsule, handled by the caller)."""
    a, b, c = float(g["size0"]), float(g["size1"]), float(g["size2"])
    if g["type"] == "box":
        X, Y, Z = 2*a, 2*b, 2*c
        return [m*(Y*Y+Z*Z)/12, m*(X*X+Z*Z)/12, m*(X*X+Y*Y)/12]
    r, h = a, b  # capsule radius, half-length along z
    L = 2*h
    vc, vs = math.pi*r*r*L, 4/3*math.pi*r**3
    mc, ms = m*vc/(vc+vs), m*vs/(vc+vs)
    izz = 0.5*mc*r*r + 0.4*ms*r*r
    ixx = mc*(3*r*r + L*L)/12 + ms*(0.4*r*r + h*h + 0.75*h*r)
    return [ixx, ixx, izz]

def rot_quat(q, v):
    w, x, y, z = q
    # v' = q v q*
    ux, uy, uz = x, y, z
    t = [2*(uy*v[2]-uz*v[1]), 2*(uz*v[0]-ux*v[2]), 2*(ux*v[1]-uy*v[0])]
    return [v[0] + w*t[0] + (uy*t[2]-uz*t[1]), v[1] + w*t[1] + (uz*t[0]-ux*t[2]), v[2] + w*t[2] + (ux*t[1]-uy*t[0])]

def inertial_xml(body, mass):
    gs = body_geoms.get(body, [])
    if not gs:
        i = 0.4*mass*0.01**2
        return f'    <inertial><origin xyz="0 0 0"/><mass value="{mass:.9g}"/><inertia ixx="{i:.6g}" ixy="0" ixz="0" iyy="{i:.6g}" iyz="0" izz="{i:.6g}"/></inertial>\n'
    vols = [geom_volume(g) for g in gs]
    V = sum(vols)
    parts = []
    for g, v in zip(gs, vols):
        m = mass*v/V
        pos = nums(g["pos_in_body"]); q = nums(g["quat_in_body_wxyz"])
        d = geom_inertia(g, m)
        # Rotate the diagonal tensor by q: I = R diag R^T
        cols = [rot_quat(q, e) for e in ([1,0,0],[0,1,0],[0,0,1])]
        I = [[sum(cols[k][i]*d[k]*cols[k][j] for k in range(3)) for j in range(3)] for i in range(3)]
        parts.append((m, pos, I))
    com = [sum(m*p[i] for m, p, _ in parts)/mass for i in range(3)]
    I = [[0.0]*3 for _ in range(3)]
    for m, p, Ii in parts:
        dd = [p[i]-com[i] for i in range(3)]
        d2 = sum(x*x for x in dd)
        for i in range(3):
            for j in range(3):
                I[i][j] += Ii[i][j] + m*((d2 if i == j else 0.0) - dd[i]*dd[j])
    return (f'    <inertial><origin xyz="{fmt(com)}"/><mass value="{mass:.9g}"/>'
            f'<inertia ixx="{I[0][0]:.6g}" ixy="{I[0][1]:.6g}" ixz="{I[0][2]:.6g}" iyy="{I[1][1]:.6g}" iyz="{I[1][2]:.6g}" izz="{I[2][2]:.6g}"/></inertial>\n')

def collision_xml(body):
    s = ""
    for g in body_geoms.get(body, []):
        pos = nums(g["pos_in_body"]); q = nums(g["quat_in_body_wxyz"])
        rpy = quat_to_rpy(*q)
        a, b, c = float(g["size0"]), float(g["size1"]), float(g["size2"])
        if g["type"] == "capsule":
            geo = f'<capsule radius="{a:.9g}" length="{2*b:.9g}"/>'
        else:
            geo = f'<box size="{2*a:.9g} {2*b:.9g} {2*c:.9g}"/>'
        s += (f'    <collision name="{g["geom"]}"><origin xyz="{fmt(pos)}" rpy="{fmt(rpy)}"/>'
              f'<geometry>{geo}</geometry></collision>\n')
    return s

ARM = ["ARTx", "ARTy", "ARTz", "ARRx", "ARRy", "ARRz"]
links_xml, joints_xml = [], []
links_xml.append('  <link name="world"/>\n')
body_mass = {j["body"]: float(j["body_mass_kg"]) for j in joints}
prev_link = "world"
for j in joints:
    name = j["joint"]
    axis = [float(j["axis_x"]), float(j["axis_y"]), float(j["axis_z"])]
    n = math.sqrt(sum(a*a for a in axis)); axis = [a/n for a in axis]
    lo, hi = float(j["range_lo_rad"]), float(j["range_hi_rad"])
    jtype = "prismatic" if j["type"] == "slide" else "revolute"
    gain = float(j["act_gain"]); damping = float(j["damping"]); armature = float(j["armature"])
    if name in ARM:
        i = ARM.index(name)
        child = "forearm" if name == "ARRz" else f"arm_{name[2:].lower()}"
        parent = "world" if i == 0 else prev_link
        if i == 0:
            pos = nums(j["body_pos_x"] + " " + j["body_pos_y"] + " " + j["body_pos_z"])
            rpy = quat_to_rpy(*nums(j["body_quat_wxyz"]))
        else:
            pos, rpy = [0, 0, 0], (0, 0, 0)
        kp, kd = 500.0, (80.0 if jtype == "prismatic" else 20.0)
        effort = 250.0
        prev_link = child
    else:
        child, parent = j["body"], j["parent_body"]
        pos = [float(j["body_pos_x"]), float(j["body_pos_y"]), float(j["body_pos_z"])]
        rpy = quat_to_rpy(*nums(j["body_quat_wxyz"]))
        kp, kd = gain, 0.0
        effort = 5.0 if j["group"] == "WR" else 2.0
    joints_xml.append(
        f'  <joint name="{name}" type="{jtype}">\n'
        f'    <parent link="{parent}"/><child link="{child}"/>\n'
        f'    <origin xyz="{fmt(pos)}" rpy="{fmt(rpy)}"/>\n'
        f'    <axis xyz="{fmt(axis)}"/>\n'
        f'    <limit lower="{lo:.9g}" upper="{hi:.9g}" effort="{effort:.9g}" velocity="10"/>\n'
        f'    <dynamics damping="{damping:.9g}" friction="0"/>\n'
        f'    <servo kp="{kp:.9g}" kd="{kd:.9g}" armature="{armature:.9g}"/>\n'
        f'  </joint>\n')
    if name in ARM and name != "ARRz":
        links_xml.append(f'  <link name="{child}"/>\n')
    else:
        links_xml.append(f'  <link name="{child}">\n' + inertial_xml(child, body_mass[child]) + collision_xml(child) + '  </link>\n')

# Named frames.
frames = [("palm_center", "palm", [0.0, 0.0, 0.038]), ("grasp_point", "palm", [0.0, -0.04, 0.038])]
for t in tips:
    frames.append((t["tip_site"][2:], t["body"], nums(t["site_pos_in_body"])))
for name, parent, pos in frames:
    links_xml.append(f'  <link name="{name}"/>\n')
    joints_xml.append(
        f'  <joint name="{name}_frame" type="fixed">\n'
        f'    <parent link="{parent}"/><child link="{name}"/>\n'
        f'    <origin xyz="{fmt(pos)}" rpy="0 0 0"/>\n'
        f'  </joint>\n')

with open(out, "w") as f:
    f.write('<?xml version="1.0"?>\n')
    f.write('<!-- Adroit-layout 30-DoF arm + hand for vt-magic. Generated by tools/gen_adroit_urdf.py\n'
            '     from the Adroit facts in tools/data/adroit (see that script for every modelling choice).\n'
            '     Units: m, kg, rad. <servo> is vt-magic\'s gain extension (crates/vt-sim/src/urdf.rs). -->\n')
    f.write('<robot name="adroit_arm_hand">\n')
    f.writelines(links_xml)
    f.writelines(joints_xml)
    f.write('</robot>\n')
print(f"wrote {out}: {len(joints)} movable joints, {len(frames)} frames")
