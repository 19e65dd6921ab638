"""Point-query timings of other libraries on the same meshes and points as raypick.

usage: points_bench.py LIB MESH.obj POINTS QUERY [--repeat K] [--threads N]
                       [--budget S] [--nsamples M] [--igl-api aabb|function]
                       [--igl-sign TYPE] [--save OUT.npy] [--answers OUT.(csv|npz|npy)]
                       [--no-cache]

LIB     open3d   Open3D's o3d.t.geometry.RaycastingScene (open3d-cpu or open3d)
        libigl   libigl's Python bindings (`igl`)
        fcpw     FCPW's Python bindings (`fcpw`, its CPU scene_3D)
POINTS  a CSV file with an `x,y,z` header (bench/points_gen.py writes them), a
        float32 .npy of shape (..., 3), or `grid:N`: the N^3 cell centres of the sdf
        grid, made in memory exactly as `points_gen.py grid` makes them
QUERY   nearest          closest point on the surface (and its distance)
        distance         unsigned distance only
        signed-distance  distance, negative inside
        inside           inside or not (`occupancy` is the same query)
        winding          generalized winding number (libigl only)
        all              no timing: only --answers / --save

What each library runs for a query (the timed call, arrays converted beforehand):
  open3d  nearest: compute_closest_points; distance: compute_distance;
          signed-distance: compute_signed_distance(nsamples=M);
          inside: compute_occupancy(nsamples=M); M defaults to 1, Open3D's default.
          build: RaycastingScene(nthreads=N) + add_triangles + one query of one point,
          which forces the BVH build Open3D defers to the first query.
  libigl  nearest, distance: igl.AABB.squared_distance on a tree built once by
          igl.AABB.init (build_s); igl.point_mesh_squared_distance is exactly init +
          squared_distance, and `--igl-api function` times that call instead (its
          build is then inside every query). winding: igl.fast_winding_number(V, F, Q)
          (the triangle-soup overload; it builds its tree inside every call, so build_s
          is null and query_s includes the build); inside: the same, winding > 0.5;
          signed-distance: igl.signed_distance(sign_type=TYPE, default
          fast_winding_number), which builds its own trees inside the call.
  fcpw    nearest, distance: scene_3D.find_closest_points (infinite radii);
          inside: scene_3D.contains (its float_3D_list overload: the numpy one leaves
          its result unwritten in fcpw 1.2.0); signed-distance: both, one after the
          other. build: set the one object's vertices and triangles, then
          build(bvh_surface_area, vectorize=True).

Threads are limited to N (default 2, what raypick uses on the benchmark machine)
before any library is imported: OMP_NUM_THREADS, MKL_NUM_THREADS,
OPENBLAS_NUM_THREADS and IGL_NUM_THREADS (libigl's igl::parallel_for reads it) are set
to N; for Open3D, whose CPU parallelism is oneTBB with no environment variable,
o3d.utility.set_max_threads(N) caps the whole process (Open3D 0.20 has it; older ones
do not) and every RaycastingScene call gets nthreads=N as well. FCPW's batch queries
start one std::thread per online CPU (std::thread::hardware_concurrency(), no setting):
with N below the CPUs this process may use, it is pinned to the first N of them
(os.sched_setaffinity; `pinned` in the output), so its threads share N cores.
query_cpu_s / query_s in the output shows the parallelism a library actually had (with
--threads 1 it was 1.0 for all three, with 2 about 1.9 on an idle 2-core machine).

Loading is not timed. The mesh is read by a small numpy OBJ reader (vertices rounded to
float32 as raypick stores them; every library gets those same coordinates, libigl as
float64) and cached beside the file as MESH.obj.npz (`--no-cache` reads the OBJ text
every time; this reader takes seconds on a 1M-triangle OBJ, which is why it is kept
out of every figure); a CSV points file is cached as POINTS.npy.

Timing: the query is run K times (default 3) and the median is reported, with min and
max; a library slow enough that the repeats pass --budget seconds (default 60) stops
early, after at least one run (`repeats` says how many ran).

Output: one JSON line on stdout: lib, version, query, api, points, triangles, threads,
load_s, build_s, query_s (median), query_min_s, query_max_s, query_cpu_s, repeats,
mpoints_per_s, and a small summary of the answers (inside: how many inside; distances:
their mean) to check two runs answer the same. Exit status 3 (and no JSON) when LIB
does not offer QUERY, 4 when LIB cannot be imported.

--save OUT.npy       the timed query's answers as .npy: float32 distances / signed
                     distances / winding numbers, bool inside, float32 (n, 3) closest
                     points; with `grid:N` reshaped to (N, N, N)
--answers OUT        every answer the library offers, one row per point, in the columns
                     `raypick nearest --fields point,distance,position,signed_distance,inside`
                     writes (point, distance, position_x/y/z, signed_distance, inside as
                     true/false; libigl adds winding); .csv, .npz (the same names as
                     arrays) or .npy (one structured array with those fields)
"""
import argparse, json, os, sys, time

QUERIES = ["nearest", "distance", "signed-distance", "inside", "winding", "all"]
SUPPORTED = {
    "open3d": {"nearest", "distance", "signed-distance", "inside"},
    "libigl": {"nearest", "distance", "signed-distance", "inside", "winding"},
    "fcpw": {"nearest", "distance", "signed-distance", "inside"},
}


def parse_args(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0],
                                 formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("lib", choices=sorted(SUPPORTED))
    ap.add_argument("mesh")
    ap.add_argument("points")
    ap.add_argument("query", choices=QUERIES + ["occupancy"])
    ap.add_argument("--repeat", type=int, default=3)
    ap.add_argument("--threads", type=int, default=2)
    ap.add_argument("--budget", type=float, default=60.0)
    ap.add_argument("--nsamples", type=int, default=1)
    ap.add_argument("--igl-api", choices=["aabb", "function"], default="aabb")
    ap.add_argument("--igl-sign", default="fast_winding_number",
                    choices=["default", "winding_number", "fast_winding_number", "pseudonormal", "unsigned"])
    ap.add_argument("--save")
    ap.add_argument("--answers")
    ap.add_argument("--no-cache", action="store_true")
    a = ap.parse_args(argv)
    if a.query == "occupancy":
        a.query = "inside"
    if a.repeat < 1 or a.threads < 1:
        ap.error("--repeat and --threads must be at least 1")
    if a.nsamples < 1 or a.nsamples % 2 == 0:
        ap.error("--nsamples must be odd")
    return a


def limit_threads(n):
    """Before any library is imported: every thread pool we know of gets N threads."""
    for k in ["OMP_NUM_THREADS", "MKL_NUM_THREADS", "OPENBLAS_NUM_THREADS", "IGL_NUM_THREADS"]:
        os.environ[k] = str(n)


# ---- input -----------------------------------------------------------------------

def load_obj(path, cache=True):
    """(V float32 (n, 3), F int64 (m, 3)) of an OBJ file; polygons become fans."""
    import numpy as np
    cpath = path + ".npz"
    if cache:
        try:
            if os.path.getmtime(cpath) >= os.path.getmtime(path):
                z = np.load(cpath)
                return z["V"], z["F"]
        except (OSError, KeyError, ValueError):
            pass
    data = open(path, "rb").read()
    lines = data.split(b"\n")
    vl = [l[2:] for l in lines if l.startswith(b"v ")]
    fl = [l[2:] for l in lines if l.startswith(b"f ")]
    del lines, data
    V = None
    if vl:
        k = len(vl[0].split())
        flat = np.fromstring(b" ".join(vl).decode("ascii"), sep=" ")
        if k >= 3 and flat.size == k * len(vl):
            V = flat.reshape(-1, k)[:, :3]
        else:  # lines with different counts (a `w`, or colours on some lines only)
            V = np.array([[float(t) for t in l.split()[:3]] for l in vl])
    if V is None or len(V) == 0:
        sys.exit(f"points_bench: {path}: no vertices")
    nv = len(V)
    text = b" ".join(fl)
    F = None
    if fl and b"/" not in text and b"-" not in text:
        flat = np.fromstring(text.decode("ascii"), sep=" ").astype(np.int64)
        if flat.size == 3 * len(fl):
            F = flat.reshape(-1, 3) - 1
    if F is None:  # polygons, v/vt/vn, relative indices: line by line
        tris = []
        for l in fl:
            ids = []
            for tok in l.split():
                k = int(tok.split(b"/", 1)[0])
                ids.append(nv + k if k < 0 else k - 1)
            for j in range(1, len(ids) - 1):
                tris.append((ids[0], ids[j], ids[j + 1]))
        F = np.array(tris, dtype=np.int64).reshape(-1, 3)
    if len(F) == 0:
        sys.exit(f"points_bench: {path}: no faces")
    if F.min() < 0 or F.max() >= nv:
        sys.exit(f"points_bench: {path}: a face refers to a vertex that is not there")
    V = np.ascontiguousarray(V, dtype=np.float32)
    F = np.ascontiguousarray(F, dtype=np.int64)
    if cache:
        try:
            np.savez(cpath + ".part.npz", V=V, F=F)
            os.replace(cpath + ".part.npz", cpath)
        except OSError:
            pass
    return V, F


def scene_bounds(V, F):
    """Bounds (float64) of the vertices the faces use: raypick's scene bounds."""
    import numpy as np
    used = V[np.unique(F)].astype(np.float64)
    return used.min(axis=0), used.max(axis=0)


def grid_points(V, F, n, margin=0.1):
    """The n^3 sdf grid cell centres, (n, n, n, 3) float32, as points_gen.py grid makes them."""
    import numpy as np
    lo, hi = scene_bounds(V, F)
    g = margin * float((hi - lo).max())
    axes = []
    for a in range(3):
        x0, x1 = float(lo[a]) - g, float(hi[a]) + g
        i = np.arange(n, dtype=np.float64)
        axes.append((x0 + (i + 0.5) * (x1 - x0) / n).astype(np.float32))
    gx, gy, gz = np.meshgrid(*axes, indexing="ij")
    return np.stack([gx, gy, gz], axis=-1)


def load_points(spec, V=None, F=None, cache=True):
    """(points float32 (n, 3), grid shape or None)."""
    import numpy as np
    if spec.startswith("grid:"):
        n = int(spec[5:])
        g = grid_points(V, F, n)
        return np.ascontiguousarray(g.reshape(-1, 3)), (n, n, n)
    if spec.endswith(".npy"):
        P = np.load(spec)
        return np.ascontiguousarray(P.reshape(-1, 3), dtype=np.float32), None
    cpath = spec + ".npy"
    if cache:
        try:
            if os.path.getmtime(cpath) >= os.path.getmtime(spec):
                return np.load(cpath), None
        except (OSError, ValueError):
            pass
    rows = []
    with open(spec, "rb") as f:
        for line in f:
            s = line.strip()
            if not s or s.startswith(b"#"):
                continue
            rows.append(s)
    if rows:
        try:
            [float(x) for x in rows[0].split(b",")]
        except ValueError:
            rows = rows[1:]  # the header
    flat = np.fromstring(b",".join(rows).decode("ascii"), sep=",", dtype=np.float64)
    if flat.size != 3 * len(rows):
        sys.exit(f"points_bench: {spec}: every line must be x,y,z")
    P = np.ascontiguousarray(flat.reshape(-1, 3).astype(np.float32))
    if cache:
        try:
            np.save(cpath + ".part.npy", P)
            os.replace(cpath + ".part.npy", cpath)
        except OSError:
            pass
    return P, None


# ---- the libraries ---------------------------------------------------------------

class Open3D:
    name = "open3d"

    def __init__(self, V, F, threads, args):
        import numpy as np
        import open3d as o3d
        self.o3d, self.np, self.threads, self.nsamples = o3d, np, threads, args.nsamples
        self.capped = False
        if hasattr(o3d.utility, "set_max_threads"):
            o3d.utility.set_max_threads(threads)
            self.capped = True
        self.V = o3d.core.Tensor.from_numpy(np.ascontiguousarray(V, dtype=np.float32))
        self.F = o3d.core.Tensor.from_numpy(np.ascontiguousarray(F, dtype=np.uint32))

    def version(self):
        import importlib.metadata as m
        for dist in ["open3d-cpu", "open3d"]:
            try:
                return f"{dist} {m.version(dist)}"
            except m.PackageNotFoundError:
                pass
        return f"open3d {self.o3d.__version__}"

    def build(self, q):
        o3d = self.o3d
        self.scene = o3d.t.geometry.RaycastingScene(nthreads=self.threads)
        self.scene.add_triangles(self.V, self.F)
        one = o3d.core.Tensor.from_numpy(self.np.zeros((1, 3), dtype=self.np.float32))
        self.scene.compute_distance(one, nthreads=self.threads)  # the deferred BVH build
        return True  # build_s is the BVH build

    def prepare(self, P):
        return self.o3d.core.Tensor.from_numpy(P)

    def api(self, q):
        return {"nearest": "RaycastingScene.compute_closest_points",
                "distance": "RaycastingScene.compute_distance",
                "signed-distance": f"RaycastingScene.compute_signed_distance(nsamples={self.nsamples})",
                "inside": f"RaycastingScene.compute_occupancy(nsamples={self.nsamples})"}[q]

    def run(self, q, T):
        s, n = self.scene, self.threads
        if q == "nearest":
            r = s.compute_closest_points(T, nthreads=n)
            return {"position": r["points"].numpy()}
        if q == "distance":
            return {"distance": s.compute_distance(T, nthreads=n).numpy()}
        if q == "signed-distance":
            return {"signed_distance": s.compute_signed_distance(T, nthreads=n, nsamples=self.nsamples).numpy()}
        if q == "inside":
            return {"inside": s.compute_occupancy(T, nthreads=n, nsamples=self.nsamples).numpy() > 0.5}
        raise KeyError(q)

    def distance_to_surface(self, Q):
        return self.run("distance", self.prepare(self.np.ascontiguousarray(Q, dtype=self.np.float32)))["distance"]

    def answers(self, T, P):
        np = self.np
        r = self.run("nearest", T)
        pos = r["position"].astype(np.float32)
        return {"distance": np.linalg.norm(pos.astype(np.float64) - P, axis=1).astype(np.float32),
                "position": pos,
                "signed_distance": self.run("signed-distance", T)["signed_distance"].astype(np.float32),
                "inside": self.run("inside", T)["inside"]}


class Libigl:
    name = "libigl"

    def __init__(self, V, F, threads, args):
        import numpy as np
        import igl
        self.igl, self.np, self.threads = igl, np, threads
        self.api_kind, self.sign = args.igl_api, args.igl_sign
        self.V = np.ascontiguousarray(V, dtype=np.float64)
        self.F = np.ascontiguousarray(F, dtype=np.int64)
        self.tree = None

    def version(self):
        import importlib.metadata as m
        return f"libigl {m.version('libigl')}"

    def build(self, q):
        # Only the AABB queries have a build that can stand apart from the query.
        if q in ("nearest", "distance", "all") and self.api_kind == "aabb" and hasattr(self.igl, "AABB"):
            self.tree = self.igl.AABB()
            self.tree.init(self.V, self.F)
            return q != "all"
        return False

    def prepare(self, P):
        return self.np.ascontiguousarray(P, dtype=self.np.float64)

    def api(self, q):
        if q in ("nearest", "distance"):
            return "igl.AABB.squared_distance" if self.tree is not None else "igl.point_mesh_squared_distance"
        if q == "signed-distance":
            return f"igl.signed_distance(sign_type={self.sign})"
        return "igl.fast_winding_number(V, F, Q)" + (" > 0.5" if q == "inside" else "")

    def _sqd(self, Q):
        if self.tree is not None:
            return self.tree.squared_distance(self.V, self.F, Q)
        return self.igl.point_mesh_squared_distance(Q, self.V, self.F)

    def _sign_type(self):
        T = self.igl.SignedDistanceType
        want = "SIGNED_DISTANCE_TYPE_" + self.sign.upper()
        return getattr(T, want)

    def run(self, q, Q):
        np = self.np
        if q == "nearest":
            d2, _, C = self._sqd(Q)
            return {"position": C, "distance": np.sqrt(d2)}
        if q == "distance":
            return {"distance": np.sqrt(self._sqd(Q)[0])}
        if q == "signed-distance":
            S = self.igl.signed_distance(Q, self.V, self.F, sign_type=self._sign_type())[0]
            return {"signed_distance": S}
        W = self.igl.fast_winding_number(self.V, self.F, Q)
        if q == "winding":
            return {"winding": W}
        if q == "inside":
            return {"inside": W > 0.5}
        raise KeyError(q)

    def distance_to_surface(self, Q):
        return self.run("distance", self.prepare(Q))["distance"]

    def answers(self, Q, P):
        np = self.np
        r = self.run("nearest", Q)
        W = self.run("winding", Q)["winding"]
        d = r["distance"]
        return {"distance": d.astype(np.float32), "position": r["position"].astype(np.float32),
                "signed_distance": np.where(W > 0.5, -d, d).astype(np.float32),
                "inside": W > 0.5, "winding": W.astype(np.float32)}


class FCPW:
    name = "fcpw"

    def __init__(self, V, F, threads, args):
        import numpy as np
        import fcpw
        self.fcpw, self.np, self.threads = fcpw, np, threads
        self.V = np.asfortranarray(V, dtype=np.float32)
        self.F = np.asfortranarray(F, dtype=np.int32)
        # FCPW's batch queries start std::thread::hardware_concurrency() threads of
        # their own (every online CPU), with no setting: fewer cores than that are had
        # by pinning the process to the first N CPUs.
        self.pinned = False
        cpus = sorted(os.sched_getaffinity(0)) if hasattr(os, "sched_getaffinity") else []
        if cpus and threads < len(cpus):
            os.sched_setaffinity(0, cpus[:threads])
            self.pinned = True

    def version(self):
        import importlib.metadata as m
        return f"fcpw {m.version('fcpw')}"

    def build(self, q):
        f = self.fcpw
        self.scene = f.scene_3D()
        self.scene.set_object_count(1)
        self.scene.set_object_vertices(self.V, 0)
        self.scene.set_object_triangles(self.F, 0)
        self.scene.build(f.aggregate_type.bvh_surface_area, True)
        return True

    def prepare(self, P):
        np, f = self.np, self.fcpw
        # The numpy form find_closest_points takes, and the float_3D_list form of
        # contains: its numpy overload leaves the result array unwritten in fcpw 1.2.0
        # (the binding takes Eigen::VectorXi&, which nanobind fills as a converted copy).
        return (np.asfortranarray(P), np.full(len(P), np.inf, dtype=np.float32),
                f.float_3D_list(list(np.ascontiguousarray(P))))

    def api(self, q):
        return {"nearest": "scene_3D.find_closest_points", "distance": "scene_3D.find_closest_points",
                "inside": "scene_3D.contains",
                "signed-distance": "scene_3D.find_closest_points + scene_3D.contains"}[q]

    def _closest(self, X):
        its = self.fcpw.interaction_3D_list()
        self.scene.find_closest_points(X[0], X[1], its)
        return its

    def _contains(self, X):
        res = self.fcpw.uint32_list()
        self.scene.contains(X[2], res)
        return res

    def run(self, q, X):
        if q in ("nearest", "distance"):
            return {"interactions": self._closest(X)}
        if q == "inside":
            return {"contains": self._contains(X)}
        if q == "signed-distance":
            return {"interactions": self._closest(X), "contains": self._contains(X)}
        raise KeyError(q)

    def unpack(self, r):
        """FCPW's lists to arrays (outside the timing: a Python loop)."""
        np = self.np
        out = dict(r)
        if "contains" in r:
            out["inside"] = np.array(list(r["contains"]), dtype=np.uint32) != 0
            del out["contains"]
        if "interactions" in r:
            its = r["interactions"]
            out["position"] = np.array([np.asarray(it.p, dtype=np.float32) for it in its],
                                       dtype=np.float32).reshape(-1, 3)
            out["distance"] = np.array([it.d for it in its], dtype=np.float32)
            del out["interactions"]
            if "inside" in out:
                out["signed_distance"] = np.where(out["inside"], -out["distance"], out["distance"])
        return out

    def distance_to_surface(self, Q):
        return self.unpack(self.run("distance", self.prepare(self.np.ascontiguousarray(Q, dtype=self.np.float32))))["distance"]

    def answers(self, X, P):
        r = self.unpack(self.run("signed-distance", X))
        return {"distance": r["distance"], "position": r["position"],
                "signed_distance": r["signed_distance"].astype(self.np.float32), "inside": r["inside"]}


LIBS = {"open3d": Open3D, "libigl": Libigl, "fcpw": FCPW}


def open_lib(name, V, F, threads, args):
    try:
        return LIBS[name](V, F, threads, args)
    except ImportError as e:
        print(f"points_bench: {name} cannot be imported: {e}", file=sys.stderr)
        sys.exit(4)


# ---- output ----------------------------------------------------------------------

def summary(r, np):
    s = {}
    if "inside" in r:
        s["inside"] = int(np.count_nonzero(r["inside"]))
    for k in ["distance", "signed_distance", "winding"]:
        if k in r:
            s["mean_" + k] = float(np.mean(np.asarray(r[k], dtype=np.float64)))
    return s


def write_answers(path, P, ans, np):
    n = len(P)
    cols = {"point": np.arange(n, dtype=np.int64), "distance": ans["distance"]}
    pos = ans["position"]
    cols.update({"position_x": pos[:, 0], "position_y": pos[:, 1], "position_z": pos[:, 2]})
    for k in ["signed_distance", "inside", "winding"]:
        if k in ans:
            cols[k] = ans[k]
    tmp = path + ".part"
    if path.endswith(".npz"):
        with open(tmp, "wb") as f:
            np.savez(f, **cols)
    elif path.endswith(".npy"):  # one structured array, a field per column
        rec = np.zeros(n, dtype=[(k, v.dtype) for k, v in cols.items()])
        for k, v in cols.items():
            rec[k] = v
        with open(tmp, "wb") as f:
            np.save(f, rec)
    else:
        with open(tmp, "w") as f:
            f.write(",".join(cols) + "\n")
            arrs = []
            for k, v in cols.items():
                if v.dtype == bool:
                    arrs.append(np.where(v, "true", "false"))
                elif k == "point":
                    arrs.append(v.astype(str))
                else:  # float32 answers, printed so that they read back exactly
                    arrs.append(np.array([repr(float(x)) for x in v.astype(np.float32)]))
            for row in zip(*arrs):
                f.write(",".join(row) + "\n")
    os.replace(tmp, path)


def save_query(path, r, q, grid, np):
    key = {"nearest": "position", "distance": "distance", "signed-distance": "signed_distance",
           "inside": "inside", "winding": "winding"}[q]
    a = np.asarray(r[key])
    a = a.astype(bool) if key == "inside" else a.astype(np.float32)
    if grid is not None:
        a = a.reshape(grid + a.shape[1:])
    np.save(path + ".part.npy", a)
    os.replace(path + ".part.npy", path)


def main(argv=None):
    a = parse_args(argv)
    limit_threads(a.threads)
    import numpy as np
    if a.query not in SUPPORTED[a.lib] | {"all"}:
        print(f"points_bench: {a.lib} offers no {a.query} query", file=sys.stderr)
        sys.exit(3)
    t0 = time.perf_counter()
    V, F = load_obj(a.mesh, cache=not a.no_cache)
    P, grid = load_points(a.points, V, F, cache=not a.no_cache)
    load_s = time.perf_counter() - t0
    lib = open_lib(a.lib, V, F, a.threads, a)
    t = time.perf_counter()
    separate_build = lib.build(a.query)
    build_s = time.perf_counter() - t
    X = lib.prepare(P)
    out = {"lib": a.lib, "version": lib.version(), "query": a.query,
           "points": int(len(P)), "triangles": int(len(F)), "threads": a.threads}
    if a.query != "all":
        times, cpus, r = [], [], None
        started = time.perf_counter()
        for _ in range(a.repeat):
            c = time.process_time()
            t = time.perf_counter()
            r = lib.run(a.query, X)
            times.append(time.perf_counter() - t)
            cpus.append(time.process_time() - c)
            if time.perf_counter() - started > a.budget:
                break
        if hasattr(lib, "unpack"):
            r = lib.unpack(r)
        if "position" in r and "distance" not in r:
            r["distance"] = np.linalg.norm(np.asarray(r["position"], np.float64) - P, axis=1)
        ts, cs = sorted(times), sorted(cpus)
        med = ts[len(ts) // 2] if len(ts) % 2 else (ts[len(ts) // 2 - 1] + ts[len(ts) // 2]) / 2
        in_query = not separate_build
        out.update({"api": lib.api(a.query), "load_s": load_s,
                    "build_s": None if in_query else build_s, "build_in_query": in_query,
                    "query_s": med, "query_min_s": ts[0], "query_max_s": ts[-1],
                    "query_cpu_s": cs[len(cs) // 2], "repeats": len(ts),
                    "mpoints_per_s": len(P) / med / 1e6})
        if a.lib == "open3d":
            out["max_threads_capped"] = lib.capped
        if a.lib == "fcpw":
            out["pinned"] = lib.pinned
        out.update(summary(r, np))
        if a.save:
            t = time.perf_counter()
            save_query(a.save, r, a.query, grid, np)
            out["save_s"] = time.perf_counter() - t
    if a.answers:
        write_answers(a.answers, P, lib.answers(X, P), np)
    print(json.dumps(out))


if __name__ == "__main__":
    main()
