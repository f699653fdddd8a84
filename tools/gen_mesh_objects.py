#!/usr/bin/env python3
"""Writes the example mesh objects of assets/meshes/ (plain Python, no dependencies):

- pebble.obj: a scan-like stone, 5,120 triangles (an icosphere subdivided 4 times, its radius
  displaced by a few seeded smooth bumps), ~7 cm across like the ball: the mesh of issue 14's
  timing (`grasps synth` on a ~5,000-triangle mesh against the ball).
- cup.obj: a mug without its handle, a surface of revolution (outer wall, rim, inner wall,
  bottom; 8.4 cm across, 9 cm tall; walls 5 mm), 960 triangles: a concave object.
- cup.urdf: cup.obj as PyBullet writes an object URDF (one link, <contact>, mesh collision).

Every mesh is closed and oriented outward (metres, z up, the base at z = 0).
Run: python3 tools/gen_mesh_objects.py
"""
import math
import os
import random

HERE = os.path.join(os.path.dirname(os.path.abspath(__file__)), "..", "assets", "meshes")


def write_obj(path, header, vertices, faces):
    with open(path, "w") as f:
        f.write(f"# {header}\n# written by tools/gen_mesh_objects.py\n")
        for v in vertices:
            f.write("v %.6f %.6f %.6f\n" % v)
        for a, b, c in faces:
            f.write(f"f {a + 1} {b + 1} {c + 1}\n")


def icosphere(levels):
    t = (1 + 5 ** 0.5) / 2
    v = [(-1, t, 0), (1, t, 0), (-1, -t, 0), (1, -t, 0), (0, -1, t), (0, 1, t),
         (0, -1, -t), (0, 1, -t), (t, 0, -1), (t, 0, 1), (-t, 0, -1), (-t, 0, 1)]
    v = [tuple(c / math.sqrt(sum(x * x for x in p)) for c in p) for p in v]
    f = [(0, 11, 5), (0, 5, 1), (0, 1, 7), (0, 7, 10), (0, 10, 11), (1, 5, 9), (5, 11, 4),
         (11, 10, 2), (10, 7, 6), (7, 1, 8), (3, 9, 4), (3, 4, 2), (3, 2, 6), (3, 6, 8),
         (3, 8, 9), (4, 9, 5), (2, 4, 11), (6, 2, 10), (8, 6, 7), (9, 8, 1)]
    for _ in range(levels):
        mid = {}

        def middle(a, b):
            key = (min(a, b), max(a, b))
            if key not in mid:
                p = [(v[a][i] + v[b][i]) / 2 for i in range(3)]
                n = math.sqrt(sum(x * x for x in p))
                v.append(tuple(x / n for x in p))
                mid[key] = len(v) - 1
            return mid[key]

        nf = []
        for a, b, c in f:
            ab, bc, ca = middle(a, b), middle(b, c), middle(c, a)
            nf += [(a, ab, ca), (b, bc, ab), (c, ca, bc), (ab, bc, ca)]
        f = nf
    return v, f


def pebble():
    rng = random.Random(14)
    v, f = icosphere(4)
    bumps = [(tuple(rng.gauss(0, 1) for _ in range(3)), rng.uniform(-0.12, 0.12), rng.uniform(2, 5))
             for _ in range(12)]
    bumps = [(tuple(c / math.sqrt(sum(x * x for x in d)) for c in d), h, k) for d, h, k in bumps]
    out = []
    for p in v:
        r = 1.0
        for d, h, k in bumps:
            r += h * math.exp(-k * (1 - sum(p[i] * d[i] for i in range(3))))
        # Semi-axes 3.8 × 3.4 × 2.8 cm: a flattish stone.
        out.append((0.038 * r * p[0], 0.034 * r * p[1], 0.028 * r * p[2]))
    zmin = min(p[2] for p in out)
    out = [(x, y, z - zmin) for x, y, z in out]
    return out, f


def cup(n=96):
    # Profile (r, z) from the outer bottom edge round to the inner bottom centre, closed by the
    # axis: revolving it gives a closed surface.
    r_out, r_in, h, bottom = 0.042, 0.037, 0.09, 0.006
    profile = [(r_out - 0.003, 0.0), (r_out, 0.003), (r_out, h), (r_in, h), (r_in, bottom)]
    vertices = [(0.0, 0.0, 0.0)]  # outer bottom centre
    ring = []
    for (r, z) in profile:
        ring.append(len(vertices))
        for k in range(n):
            a = 2 * math.pi * k / n
            vertices.append((r * math.cos(a), r * math.sin(a), z))
    vertices.append((0.0, 0.0, bottom))  # inner bottom centre
    top = len(vertices) - 1
    faces = []
    for k in range(n):
        k1 = (k + 1) % n
        faces.append((0, ring[0] + k1, ring[0] + k))  # outer bottom, facing -z
        for j in range(len(profile) - 1):
            a, b = ring[j], ring[j + 1]
            faces.append((a + k, a + k1, b + k1))
            faces.append((a + k, b + k1, b + k))
        faces.append((top, ring[-1] + k, ring[-1] + k1))  # inner bottom, facing +z
    return vertices, faces


URDF = """<?xml version="1.0"?>
<!-- cup.obj as PyBullet writes an object URDF; written by tools/gen_mesh_objects.py -->
<robot name="cup">
  <link name="baseLink">
    <contact>
      <lateral_friction value="0.9"/>
      <rolling_friction value="0.0"/>
      <spinning_friction value="0.001"/>
    </contact>
    <inertial>
      <origin rpy="0 0 0" xyz="0 0 0.04"/>
      <mass value="0.25"/>
      <inertia ixx="3e-4" ixy="0" ixz="0" iyy="3e-4" iyz="0" izz="2e-4"/>
    </inertial>
    <visual>
      <geometry><mesh filename="package://cup.obj" scale="1 1 1"/></geometry>
      <material name="white"><color rgba="1 1 1 1"/></material>
    </visual>
    <collision>
      <geometry><mesh filename="package://cup.obj" scale="1 1 1"/></geometry>
    </collision>
  </link>
</robot>
"""

if __name__ == "__main__":
    os.makedirs(HERE, exist_ok=True)
    v, f = pebble()
    write_obj(os.path.join(HERE, "pebble.obj"), f"scan-like pebble, {len(f)} triangles", v, f)
    v, f = cup()
    write_obj(os.path.join(HERE, "cup.obj"), f"cup (a mug without its handle), {len(f)} triangles", v, f)
    with open(os.path.join(HERE, "cup.urdf"), "w") as fh:
        fh.write(URDF)
    print("wrote", HERE)
