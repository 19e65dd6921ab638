"""Checks raypick's point-query answers against another library's on the same points.

usage: compare_points.py MESH.obj POINTS.csv [--raypick BIN | --raypick-csv FILE]
                         [--peer open3d|libigl|fcpw] [--threads N] [--nsamples M]
                         [--peer-only] [--write-peer FILE.csv] [--keep FILE.csv]
                         [--watertight yes|no|auto] [--json]
                         [--dist-rel R] [--dist-abs A] [--pos-tol P] [--pos-frac X]
                         [--sign-band B] [--sign-frac Y]

Not run by CI (it needs the peer library; bench/run.sh sets up a venv that has them):
  target/bench-peers-venv/bin/python bench/compare_points.py \\
      target/bench-data/sphere7.obj target/bench-data/pts_sphere7_200000.csv

raypick's side runs
  raypick nearest MESH --points POINTS --fields index,distance,position,signed_distance,inside -o OUT.csv
(with --threads N -q), whose CSV has the columns index, distance, position_x,
position_y, position_z, signed_distance, inside (true/false); --raypick-csv reads such
a file instead of running raypick. BIN defaults to target/tuned/raypick, then
target/release/raypick, then `raypick` on PATH. The `index` column, when present, is
the 0-based input index and places each row; without it rows are taken in input order.
Every point must have exactly one row; an empty cell is a missing answer and counts as
a disagreement.

The peer's side (default Open3D's RaycastingScene: compute_closest_points,
compute_signed_distance and compute_occupancy with nsamples=M, default 3, so that the
reference sign is a majority of three rays) comes from bench/points_bench.py in this
process. --peer-only checks the peer alone (its closest points against its own
distances, occupancy against the sign of its signed distance, nsamples 1 against M)
and is what can run before raypick has `nearest`; --write-peer writes the peer's
answers in raypick's CSV columns (then `--raypick-csv` on that file must agree).

What is compared (diag: the diagonal of the scene bounds):
  distance   |d_raypick - d_peer|; the relative difference |d_r - d_p| / max(d_p, A·diag)
             is reported (max, median, 99th and 99.9th percentile). Fails when any
             point has |d_r - d_p| > R·d_p + A·diag (R = 1e-5, A = 1e-6: both compute
             in float32, whose rounding at these coordinates is about 1e-7 of diag).
  position   the fraction of points whose closest positions are more than P·diag apart
             (P = 1e-5) is reported. Such a position is still right when it lies on the
             surface (the peer's distance from it to the mesh at most A·diag) and is as
             far from the point as the peer's (within the distance tolerance): a tie, or a near-tie of nearly coplanar triangles, where
             float32 rounding of distances (about 1e-7 of d) moves the closest point by
             up to about sqrt(1e-7)·d; these are counted apart. Fails when more than X
             of the points (default 0) have a position that is not.
  sign       on a watertight mesh only (every edge, after welding equal positions,
             shared by exactly two triangles; --watertight forces the answer): among
             points farther than B·diag from the surface (B = 1e-3, by the peer's
             distance), the fraction whose sign of signed_distance differs from the
             peer's, and whose `inside` differs from the peer's occupancy. Fails when
             either is above Y (default 0: every such point must agree).
  raypick's own answers must hold together: |position - point| = distance and
             |signed_distance| = distance within the distance tolerance, and inside
             agrees with signed_distance < 0 beyond the sign band (on a watertight mesh).

Exit status: 0 all within tolerance, 1 a disagreement beyond it, 2 raypick failed or
its output could not be read (or bad arguments).
"""
import argparse, csv, json, math, os, shutil, subprocess, sys, tempfile

HERE = os.path.dirname(os.path.abspath(__file__))
ROOT = os.path.dirname(HERE)
sys.path.insert(0, HERE)
import points_bench as pb  # noqa: E402

FIELDS = "index,distance,position,signed_distance,inside"
COLUMNS = ["distance", "position_x", "position_y", "position_z", "signed_distance", "inside"]


def parse_args():
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0],
                                 formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("mesh")
    ap.add_argument("points")
    src = ap.add_mutually_exclusive_group()
    src.add_argument("--raypick", help="the raypick binary")
    src.add_argument("--raypick-csv", help="read raypick's answers from this CSV instead of running it")
    src.add_argument("--peer-only", action="store_true", help="check the peer library alone")
    ap.add_argument("--peer", choices=sorted(pb.LIBS), default="open3d")
    ap.add_argument("--threads", type=int, default=2)
    ap.add_argument("--nsamples", type=int, default=3)
    ap.add_argument("--write-peer", help="write the peer's answers as CSV in raypick's columns")
    ap.add_argument("--keep", help="keep raypick's CSV output here")
    ap.add_argument("--watertight", choices=["yes", "no", "auto"], default="auto")
    ap.add_argument("--json", action="store_true", help="also print the figures as one JSON line")
    ap.add_argument("--dist-rel", type=float, default=1e-5)
    ap.add_argument("--dist-abs", type=float, default=1e-6)
    ap.add_argument("--pos-tol", type=float, default=1e-5)
    ap.add_argument("--pos-frac", type=float, default=0.0)
    ap.add_argument("--sign-band", type=float, default=1e-3)
    ap.add_argument("--sign-frac", type=float, default=0.0)
    return ap.parse_args()


def fail_input(msg):
    print(f"compare_points: {msg}", file=sys.stderr)
    sys.exit(2)


# ---- raypick's side ----------------------------------------------------------------

def find_raypick(given):
    if given:
        return given
    for prof in ["tuned", "release"]:
        p = os.path.join(os.environ.get("CARGO_TARGET_DIR", os.path.join(ROOT, "target")), prof, "raypick")
        if os.access(p, os.X_OK):
            return p
    p = shutil.which("raypick")
    if p:
        return p
    fail_input("no raypick binary: build it (cargo build --release) or pass --raypick BIN")


def run_raypick(binary, mesh, points, threads, out):
    cmd = [binary, "nearest", mesh, "--points", points, "--fields", FIELDS, "-o", out,
           "--threads", str(threads), "-q"]
    print("running: " + " ".join(cmd), file=sys.stderr)
    try:
        r = subprocess.run(cmd, capture_output=True, text=True)
    except OSError as e:
        fail_input(f"cannot run {binary}: {e}")
    if r.returncode != 0:
        sys.stderr.write(r.stderr)
        fail_input(f"raypick nearest exited with status {r.returncode}")


def read_raypick_csv(path, n, np):
    """Arrays of raypick's answers, NaN (or None for inside) where a cell is empty."""
    def num(s):
        s = s.strip()
        return float(s) if s else math.nan

    def flag(s):
        s = s.strip().lower()
        if s in ("true", "1"):
            return 1
        if s in ("false", "0"):
            return 0
        if s == "":
            return -1
        raise ValueError(f"not a boolean: {s!r}")

    try:
        f = open(path, newline="")
    except OSError as e:
        fail_input(f"cannot read {path}: {e}")
    with f:
        rd = csv.reader(f)
        try:
            header = [h.strip() for h in next(rd)]
        except StopIteration:
            fail_input(f"{path} is empty")
        missing = [c for c in COLUMNS if c not in header]
        if missing:
            fail_input(f"{path} lacks the column(s) {', '.join(missing)} (header: {','.join(header)})")
        col = {c: header.index(c) for c in header}
        out = {c: np.full(n, np.nan) for c in COLUMNS if c != "inside"}
        out["inside"] = np.full(n, -1, dtype=np.int8)
        seen = np.zeros(n, dtype=bool)
        row_no = 0
        for line_no, row in enumerate(rd, start=2):
            if not row or (len(row) == 1 and not row[0].strip()):
                continue
            if len(row) != len(header):
                fail_input(f"{path}:{line_no}: {len(row)} cells, the header has {len(header)}")
            try:
                i = int(row[col["index"]]) if "index" in col else row_no
                if not 0 <= i < n:
                    fail_input(f"{path}:{line_no}: point {i} is not one of the {n} input points")
                if seen[i]:
                    fail_input(f"{path}:{line_no}: a second row for point {i}")
                seen[i] = True
                for c in COLUMNS:
                    if c == "inside":
                        out[c][i] = flag(row[col[c]])
                    else:
                        out[c][i] = num(row[col[c]])
            except ValueError as e:
                fail_input(f"{path}:{line_no}: {e}")
            row_no += 1
    if not seen.all():
        fail_input(f"{path}: {int((~seen).sum())} of the {n} points have no row "
                   f"(first: point {int(np.argmin(seen))})")
    out["position"] = np.stack([out.pop("position_x"), out.pop("position_y"), out.pop("position_z")], axis=1)
    return out


# ---- the mesh ------------------------------------------------------------------------

def is_watertight(V, F, np):
    """Every edge, after welding vertices at equal positions, in exactly two triangles."""
    _, weld = np.unique(V, axis=0, return_inverse=True)
    G = weld.reshape(-1)[F]
    G = G[(G[:, 0] != G[:, 1]) & (G[:, 1] != G[:, 2]) & (G[:, 2] != G[:, 0])]
    E = np.concatenate([G[:, [0, 1]], G[:, [1, 2]], G[:, [2, 0]]])
    E.sort(axis=1)
    _, counts = np.unique(E, axis=0, return_counts=True)
    return bool(len(counts)) and bool((counts == 2).all())


# ---- the checks ------------------------------------------------------------------------

class Report:
    def __init__(self):
        self.failed = []
        self.figures = {}

    def line(self, s):
        print(s)

    def check(self, name, ok, detail):
        self.line(f"  [{'ok' if ok else 'FAIL'}] {name}: {detail}")
        if not ok:
            self.failed.append(name)


def pct(x, q, np):
    return float(np.percentile(x, q)) if len(x) else 0.0


def compare(rp, peer, P, diag, watertight, a, rep, np, on_surface, who="raypick"):
    n = len(P)
    dp = peer["distance"].astype(np.float64)
    dr = rp["distance"]
    floor = a.dist_abs * diag
    tol = a.dist_rel * dp + floor

    # distances
    miss = np.isnan(dr)
    diff = np.abs(dr - dp)
    rel = diff / np.maximum(dp, floor)
    relv = rel[~miss]
    bad = miss | (diff > tol)
    rep.figures.update({"distance_rel_max": float(relv.max()) if len(relv) else None,
                        "distance_rel_p50": pct(relv, 50, np), "distance_rel_p99": pct(relv, 99, np),
                        "distance_rel_p999": pct(relv, 99.9, np), "distance_bad": int(bad.sum()),
                        "distance_missing": int(miss.sum())})
    rep.check("distance", not bad.any(),
              f"relative difference max {rep.figures['distance_rel_max'] or 0:.3g}, median "
              f"{rep.figures['distance_rel_p50']:.3g}, p99 {rep.figures['distance_rel_p99']:.3g}, "
              f"p99.9 {rep.figures['distance_rel_p999']:.3g}; {int(bad.sum())} of {n} beyond "
              f"{a.dist_rel:g}·d + {a.dist_abs:g}·diag" + (f" ({int(miss.sum())} missing)" if miss.any() else ""))
    if bad.any():
        for i in np.flatnonzero(bad)[:5]:
            rep.line(f"      point {i} {P[i].tolist()}: {who} {dr[i]!r}, peer {dp[i]!r}")

    # closest positions
    pr, pp = rp["position"], peer["position"].astype(np.float64)
    sep = np.linalg.norm(pr - pp, axis=1)
    far = np.isnan(sep) | (sep > a.pos_tol * diag)
    # A position apart from the peer's is still a right answer when it lies on the
    # surface (the peer's distance from it to the mesh within A·diag) at the same
    # distance from the point: a tie, or a near-tie of nearly coplanar triangles, where
    # float32 rounding of the distance (~1e-7 relative) moves the closest point by up
    # to ~sqrt(1e-7)·d.
    off = np.full(n, np.inf)
    idx = np.flatnonzero(far & ~np.isnan(sep))
    if len(idx):
        off[idx] = on_surface(pr[idx].astype(np.float32))
    reach = np.linalg.norm(pr - P.astype(np.float64), axis=1)  # |position - point|
    ties = far & (off <= floor) & (np.abs(reach - dp) <= tol)
    wrong = far & ~ties
    frac = float(far.mean())
    wfrac = float(wrong.mean())
    rep.figures.update({"position_differ": int(far.sum()), "position_ties": int(ties.sum()),
                        "position_differ_frac": frac, "position_wrong": int(wrong.sum())})
    rep.check("position", wfrac <= a.pos_frac,
              f"{int(far.sum())} of {n} ({frac:.2e}) more than {a.pos_tol:g}·diag from the peer's, "
              f"{int(ties.sum())} of them equally close points on the surface, {int(wrong.sum())} "
              f"not (limit {a.pos_frac:g} of the points)")
    for i in np.flatnonzero(wrong)[:5]:
        rep.line(f"      point {i} {P[i].tolist()}: {who} {pr[i].tolist()} ({off[i]:.3g} off the "
                 f"surface), peer {pp[i].tolist()}")

    # raypick's answers among themselves
    inc = ~miss & (np.abs(reach - dr) > a.dist_rel * dr + floor)
    sd = rp["signed_distance"]
    inc_sd = ~np.isnan(sd) & ~miss & (np.abs(np.abs(sd) - dr) > a.dist_rel * dr + floor)
    sdm = np.isnan(sd)
    rep.check(f"{who}'s position, distance and signed_distance agree",
              not (inc.any() or inc_sd.any() or sdm.any()),
              f"{int(inc.sum())} with |position - point| ≠ distance, {int(inc_sd.sum())} with "
              f"|signed_distance| ≠ distance, {int(sdm.sum())} without a signed_distance")

    # signs
    band = dp > a.sign_band * diag
    rep.figures["sign_points"] = int(band.sum())
    if not watertight:
        rep.line("  [skip] sign: the mesh is not watertight (signs are not defined by it alone)")
        return
    sp = peer["signed_distance"] < 0
    sr = sd < 0
    sgn = band & (np.isnan(sd) | (sr != sp))
    ins_p = peer["inside"].astype(bool)
    ins_r = rp["inside"]
    ins = band & ((ins_r < 0) | ((ins_r == 1) != ins_p))
    own_ins = band & (ins_r >= 0) & ~np.isnan(sd) & ((ins_r == 1) != sr)
    nb = max(int(band.sum()), 1)
    rep.figures.update({"sign_differ": int(sgn.sum()), "inside_differ": int(ins.sum()),
                        "own_inside_vs_sign": int(own_ins.sum())})
    rep.check("sign of signed_distance", sgn.sum() / nb <= a.sign_frac,
              f"{int(sgn.sum())} of the {int(band.sum())} points farther than {a.sign_band:g}·diag differ; "
              f"limit {a.sign_frac:g}")
    rep.check("inside", ins.sum() / nb <= a.sign_frac,
              f"{int(ins.sum())} of the {int(band.sum())} points farther than {a.sign_band:g}·diag differ "
              f"from the peer's occupancy; limit {a.sign_frac:g}")
    rep.check(f"{who}'s inside agrees with its signed_distance < 0", own_ins.sum() / nb <= a.sign_frac,
              f"{int(own_ins.sum())} of the {int(band.sum())} points disagree")
    for i in np.flatnonzero(sgn | ins)[:5]:
        rep.line(f"      point {i} {P[i].tolist()}: {who} signed {sd[i]!r} inside {int(ins_r[i])}, "
                 f"peer signed {float(peer['signed_distance'][i])!r} inside {bool(ins_p[i])}")


def peer_self_check(lib, X, P, peer, diag, watertight, a, rep, np):
    """What can be checked of the peer alone."""
    if a.peer == "open3d":
        dist = lib.scene.compute_distance(X, nthreads=a.threads).numpy().astype(np.float64)
        rep.figures["peer_distance_vs_closest_rel_max"] = float(
            (np.abs(dist - peer["distance"]) / np.maximum(dist, a.dist_abs * diag)).max())
        ok = np.abs(dist - peer["distance"]) <= a.dist_rel * dist + a.dist_abs * diag
        rep.check("Open3D compute_distance = |compute_closest_points - point|", ok.all(),
                  f"{int((~ok).sum())} of {len(P)} differ (relative max "
                  f"{rep.figures['peer_distance_vs_closest_rel_max']:.3g})")
        sdist = np.abs(peer["signed_distance"].astype(np.float64))
        ok = np.abs(sdist - dist) <= a.dist_rel * dist + a.dist_abs * diag
        rep.check("Open3D |compute_signed_distance| = compute_distance", ok.all(),
                  f"{int((~ok).sum())} of {len(P)} differ")
    if not watertight:
        rep.line("  [skip] peer signs: the mesh is not watertight")
        return
    band = peer["distance"] > a.sign_band * diag
    nb = max(int(band.sum()), 1)
    d = band & ((peer["signed_distance"] < 0) != peer["inside"].astype(bool))
    rep.check(f"{a.peer}'s inside agrees with its signed distance < 0", d.sum() / nb <= a.sign_frac,
              f"{int(d.sum())} of the {int(band.sum())} points farther than {a.sign_band:g}·diag disagree")
    if a.peer == "open3d" and a.nsamples != 1:
        one = lib.scene.compute_occupancy(X, nthreads=a.threads, nsamples=1).numpy() > 0.5
        d1 = band & (one != peer["inside"].astype(bool))
        rep.figures["open3d_nsamples1_vs_m"] = int(d1.sum())
        rep.line(f"  [info] Open3D occupancy with nsamples=1 differs from nsamples={a.nsamples} on "
                 f"{int(d1.sum())} of those points")


def main():
    a = parse_args()
    pb.limit_threads(a.threads)
    import numpy as np
    V, F = pb.load_obj(a.mesh)
    P, grid = pb.load_points(a.points, V, F)
    if grid is not None:
        fail_input("compare_points takes a points file, not a grid")
    lo, hi = pb.scene_bounds(V, F)
    diag = float(np.linalg.norm(hi - lo))
    watertight = {"yes": True, "no": False}.get(a.watertight)
    if watertight is None:
        watertight = is_watertight(V, F, np)
    print(f"{a.mesh}: {len(F)} triangles, {'watertight' if watertight else 'not watertight'}, "
          f"diagonal {diag:.6g}; {len(P)} points from {a.points}")

    # raypick first, so that a failure of it is reported before the slower peer queries.
    rp = None
    if not a.peer_only:
        if a.raypick_csv:
            out = a.raypick_csv
        else:
            binary = find_raypick(a.raypick)
            tmpdir = None
            if a.keep:
                out = a.keep
            else:
                tmpdir = tempfile.mkdtemp(prefix="compare_points.")
                out = os.path.join(tmpdir, "raypick.csv")
            run_raypick(binary, a.mesh, a.points, a.threads, out)
        rp = read_raypick_csv(out, len(P), np)
        if not a.raypick_csv and not a.keep:
            shutil.rmtree(tmpdir, ignore_errors=True)

    a.igl_api, a.igl_sign = "aabb", "fast_winding_number"
    lib = pb.open_lib(a.peer, V, F, a.threads, a)
    lib.build("all")
    X = lib.prepare(P)
    peer = lib.answers(X, P)
    if a.write_peer:
        pb.write_answers(a.write_peer, P, peer, np)
        print(f"wrote {a.peer}'s answers to {a.write_peer}")

    rep = Report()
    print(f"{a.peer} ({lib.version()}, nsamples={a.nsamples} where it applies)"
          + ("" if a.peer_only else " vs raypick") + ":")
    if a.peer_only:
        peer_self_check(lib, X, P, peer, diag, watertight, a, rep, np)
    else:
        compare(rp, peer, P, diag, watertight, a, rep, np, lambda Q: lib.distance_to_surface(Q))
    if a.json:
        print(json.dumps({"mesh": a.mesh, "points": int(len(P)), "peer": lib.version(),
                          "watertight": watertight, "failed": rep.failed, **rep.figures}))
    if rep.failed:
        print(f"DISAGREEMENT: {', '.join(rep.failed)}")
        sys.exit(1)
    print("agreement within the stated tolerances")


if __name__ == "__main__":
    main()
