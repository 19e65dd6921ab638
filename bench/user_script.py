"""The script a Python user would write instead of `raypick cast`: trimesh + embreex.

usage: user_script.py MESH.obj RAYS.csv OUT.csv

Loads the mesh with trimesh, reads the rays with numpy, traces the closest hit with
trimesh's embreex-backed intersector, writes ray, hit, t, position, triangle as CSV.
bench/run.sh times the whole process against `raypick cast` on the same files.
"""
import sys
import numpy as np
import trimesh

mesh_path, rays_path, out_path = sys.argv[1:4]
mesh = trimesh.load(mesh_path, process=False, force="mesh")
rays = np.loadtxt(rays_path, delimiter=",", skiprows=1)
o, d = rays[:, 0:3], rays[:, 3:6]
tri, ray, loc = mesh.ray.intersects_id(o, d, multiple_hits=False, return_locations=True)
n = len(rays)
t = np.full(n, np.nan)
t[ray] = np.linalg.norm(loc - o[ray], axis=1)
pos = np.full((n, 3), np.nan)
pos[ray] = loc
tri_all = np.full(n, -1)
tri_all[ray] = tri
hit = np.zeros(n, dtype=bool)
hit[ray] = True
with open(out_path, "w") as f:
    f.write("ray,hit,t,position_x,position_y,position_z,triangle\n")
    np.savetxt(f, np.column_stack([np.arange(n), hit, t, pos, tri_all]), delimiter=",",
               fmt=["%d", "%d", "%.9g", "%.9g", "%.9g", "%.9g", "%d"])
