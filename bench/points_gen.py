"""Query points for the point-query benchmark (standard library only, deterministic).

usage: points_gen.py random MESH.obj N OUT.csv [--seed S] [--scale F]
       points_gen.py grid   MESH.obj N OUT.(csv|npy) [--margin F]

random  N points uniform in the mesh's bounding box scaled by F (default 1.5) about
        its centre: p = c + h * (2u - 1), with c the box's centre, h its half extent
        times F, u uniform in [0, 1) from Python's Mersenne Twister seeded with S
        (default 7; the same numbers on every machine and Python 3 version). Written as
        CSV with the header `x,y,z`, the form `raypick bench --points` and
        `raypick nearest --points` read.
grid    the N^3 cell centres of the sdf grid: the box grown by F (default 0.1) times its
        largest side on every side, [x0, x1] per axis, x_i = x0 + (i + 0.5)(x1 - x0)/N,
        rows in C order [i][j][k] with i (x) slowest. `.npy` holds a float32 array of
        shape (N, N, N, 3); `.csv` the same rows with the `x,y,z` header. raypick makes
        this grid itself (`raypick sdf --grid N`); the file is for the other libraries
        (bench/points_bench.py also makes it in memory from `grid:N`, with the same
        arithmetic).

The box is that of the vertices the faces use (raypick's scene bounds), each
coordinate rounded to float32 first as raypick stores it; the arithmetic is in
float64 and every coordinate written is rounded to float32 and printed exactly (the
shortest decimal of that float64 value), so float32 and float64 readers get the same
points. Faces may be polygons and use `v/vt/vn` and negative indices.
"""
import argparse, array, os, random, struct, sys


def obj_bounds(path):
    """(lo, hi) of the float32 vertices the faces of an OBJ file refer to."""
    xs = array.array("f")
    faces = []
    with open(path, "rb") as f:
        for line in f:
            if line.startswith(b"v "):
                t = line.split()
                xs.extend((float(t[1]), float(t[2]), float(t[3])))
            elif line.startswith(b"f "):
                faces.append(line)
    nv = len(xs) // 3
    if nv == 0:
        sys.exit(f"points_gen: {path}: no vertices")
    used = bytearray(nv)
    seen = 0
    # Negative (relative) indices are taken against all the file's vertices, which is
    # right for files that list every vertex before the faces (as most writers do).
    for line in faces:
        for tok in line.split()[1:]:
            k = int(tok.split(b"/", 1)[0])
            k = nv + k if k < 0 else k - 1
            if 0 <= k < nv and not used[k]:
                used[k] = 1
                seen += 1
    if seen == 0:
        sys.exit(f"points_gen: {path}: no faces")
    lo = [float("inf")] * 3
    hi = [float("-inf")] * 3
    for k in range(nv):
        if used[k]:
            for a in range(3):
                x = xs[3 * k + a]
                if x < lo[a]:
                    lo[a] = x
                if x > hi[a]:
                    hi[a] = x
    return lo, hi


def f32(x):
    return struct.unpack("<f", struct.pack("<f", x))[0]


def random_points(lo, hi, n, seed=7, scale=1.5):
    rng = random.Random(seed)
    c = [(lo[a] + hi[a]) / 2 for a in range(3)]
    h = [(hi[a] - lo[a]) / 2 * scale for a in range(3)]
    for _ in range(n):
        yield tuple(f32(c[a] + h[a] * (2.0 * rng.random() - 1.0)) for a in range(3))


def grid_axes(lo, hi, n, margin=0.1):
    """The N cell-centre coordinates along each axis (float32 values as float64)."""
    g = margin * max(hi[a] - lo[a] for a in range(3))
    axes = []
    for a in range(3):
        x0, x1 = lo[a] - g, hi[a] + g
        axes.append([f32(x0 + (i + 0.5) * (x1 - x0) / n) for i in range(n)])
    return axes


def write_csv(path, pts):
    out = sys.stdout if path == "-" else open(path, "w")
    out.write("x,y,z\n")
    w = out.write
    for p in pts:
        w(f"{p[0]!r},{p[1]!r},{p[2]!r}\n")
    if out is not sys.stdout:
        out.close()


def write_grid_npy(path, axes, n):
    """A float32 (N, N, N, 3) .npy file, written without numpy."""
    header = "{'descr': '<f4', 'fortran_order': False, 'shape': (%d, %d, %d, 3), }" % (n, n, n)
    pad = 64 - (10 + len(header) + 1) % 64
    header = header + " " * pad + "\n"
    with open(path, "wb") as f:
        f.write(b"\x93NUMPY\x01\x00" + struct.pack("<H", len(header)) + header.encode("latin1"))
        ax, ay, az = axes
        for x in ax:
            for y in ay:
                row = array.array("f")
                for z in az:
                    row.extend((x, y, z))
                if sys.byteorder != "little":
                    row.byteswap()
                f.write(row.tobytes())


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0],
                                 formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("mode", choices=["random", "grid"])
    ap.add_argument("mesh")
    ap.add_argument("n", type=int)
    ap.add_argument("out")
    ap.add_argument("--seed", type=int, default=7)
    ap.add_argument("--scale", type=float, default=1.5)
    ap.add_argument("--margin", type=float, default=0.1)
    a = ap.parse_args()
    if a.n < 1:
        ap.error("N must be at least 1")
    lo, hi = obj_bounds(a.mesh)
    tmp = a.out + ".part" if a.out != "-" else a.out
    if a.mode == "random":
        write_csv(tmp, random_points(lo, hi, a.n, a.seed, a.scale))
    else:
        axes = grid_axes(lo, hi, a.n, a.margin)
        if a.out.endswith(".npy"):
            write_grid_npy(tmp, axes, a.n)
        else:
            write_csv(tmp, ((x, y, z) for x in axes[0] for y in axes[1] for z in axes[2]))
    if tmp != a.out:
        os.replace(tmp, a.out)  # no half-written file is left under the final name


if __name__ == "__main__":
    main()
