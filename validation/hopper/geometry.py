"""STL of a flat-bottomed cylindrical bin with a central round orifice (metres).

    python geometry.py --D 0.015 [--W 0.096 --H 0.160 --n 72] [--out DIR]

writes  DIR/bin_D<mm>.stl   the bin: floor (plate with a hole of diameter D) + side wall, open top
        DIR/plug_D<mm>.stl  a disc of diameter D closing the hole (removed to start the discharge)
Normals point out of the bin (floor and plug: -z; wall: radially outward). Each mesh is checked with
trimesh: no degenerate faces, consistent winding, the expected area.
"""
import argparse
import os

import numpy as np
import trimesh


def _ring(r, z, n):
    t = 2 * np.pi * np.arange(n) / n
    return np.column_stack([r * np.cos(t), r * np.sin(t), np.full(n, z)])


def _strip(i0, i1, n, flip):
    """Quads between two rings of n vertices (offsets i0, i1) as 2n triangles."""
    a = i0 + np.arange(n)
    b = i0 + (np.arange(n) + 1) % n
    c = i1 + (np.arange(n) + 1) % n
    d = i1 + np.arange(n)
    f = np.vstack([np.column_stack([a, b, c]), np.column_stack([a, c, d])])
    return f[:, ::-1] if flip else f


def floor_with_hole(D, W, n):
    """Annulus D/2 <= r <= W/2 at z = 0, rings spaced geometrically so the triangles stay near-equilateral."""
    r0, r1 = D / 2, W / 2
    q = 1 + 2 * np.pi / n
    m = max(1, int(np.ceil(np.log(r1 / r0) / np.log(q))))
    radii = r0 * (r1 / r0) ** (np.arange(m + 1) / m)
    v = np.vstack([_ring(r, 0.0, n) for r in radii])
    # ring k -> k+1 is outward: (a, b, c) = tangent then outward, tangent x radial = -z
    f = np.vstack([_strip(k * n, (k + 1) * n, n, flip=False) for k in range(m)])
    return trimesh.Trimesh(v, f, process=False)


def side_wall(W, H, n):
    """Cylinder r = W/2, 0 <= z <= H, rows about one chord high, normals radially outward."""
    chord = np.pi * W / n
    m = max(1, int(np.ceil(H / chord)))
    v = np.vstack([_ring(W / 2, H * k / m, n) for k in range(m + 1)])
    f = np.vstack([_strip(k * n, (k + 1) * n, n, flip=False) for k in range(m)])
    return trimesh.Trimesh(v, f, process=False)


def plug(D, n):
    """Disc of diameter D at z = 0 (a fan about the centre), normals -z."""
    v = np.vstack([[0.0, 0.0, 0.0], _ring(D / 2, 0.0, n)])
    i = np.arange(n)
    f = np.column_stack([np.zeros(n, int), 1 + (i + 1) % n, 1 + i])  # clockwise from +z: -z normal
    return trimesh.Trimesh(v, f, process=False)


def check(mesh, area, normal_test, name):
    """Fail loudly on degenerate faces, inconsistent winding, wrong area or a wrongly facing normal."""
    assert mesh.nondegenerate_faces(height=1e-9).all(), f"{name}: degenerate faces"
    assert mesh.is_winding_consistent, f"{name}: winding not consistent"
    assert abs(mesh.area - area) / area < 0.01, f"{name}: area {mesh.area} vs {area}"
    assert normal_test(mesh), f"{name}: normals do not face out of the bin"


def build(D, W, H, n):
    fl, wall = floor_with_hole(D, W, n), side_wall(W, H, n)
    # the polygon's ring r is inscribed in the circle: areas compared with the polygon's own
    poly = lambda r: 0.5 * n * r * r * np.sin(2 * np.pi / n)
    check(fl, poly(W / 2) - poly(D / 2), lambda m: (m.face_normals[:, 2] < -0.999).all(), "floor")
    check(wall, n * W * np.sin(np.pi / n) * H, lambda m: (np.einsum(
        "ij,ij->i", m.face_normals[:, :2], m.triangles_center[:, :2]) > 0).all(), "wall")
    b = trimesh.util.concatenate([fl, wall])
    b.merge_vertices()  # the floor's outer ring and the wall's bottom ring are the same vertices
    assert b.is_winding_consistent, "bin: winding not consistent"
    p = plug(D, n)
    check(p, poly(D / 2), lambda m: (m.face_normals[:, 2] < -0.999).all(), "plug")
    return b, p


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--D", type=float, required=True, help="orifice diameter [m]")
    ap.add_argument("--W", type=float, default=0.096, help="bin diameter [m]")
    ap.add_argument("--H", type=float, default=0.160, help="bin height [m]")
    ap.add_argument("--n", type=int, default=72, help="segments round the circumference")
    ap.add_argument("--out", default=".")
    a = ap.parse_args()
    b, p = build(a.D, a.W, a.H, a.n)
    os.makedirs(a.out, exist_ok=True)
    tag = f"D{a.D * 1e3:.1f}mm"
    for mesh, name in ((b, "bin"), (p, "plug")):
        path = os.path.join(a.out, f"{name}_{tag}.stl")
        mesh.export(path, file_type="stl_ascii")  # LIGGGHTS 3.8 reads ASCII STL
        print(f"{path}: {len(mesh.faces)} triangles, area {mesh.area:.6g} m^2")


if __name__ == "__main__":
    main()
