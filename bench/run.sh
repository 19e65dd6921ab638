#!/usr/bin/env bash
# raypick's benchmark: generates the scenes and rays, runs `raypick bench` and
# `raypick cast`, and (when Python with embreex is available) Embree on the same
# scenes and rays in the same run, alternating the two; writes the report with
# bench/report.py.
#
#   bench/run.sh            full run (7-10 minutes on 2 cores, about 1.1 GB of scratch)
#   bench/run.sh --quick    smaller scenes and fewer repeats
#   bench/run.sh --no-embree
#
# Environment: BENCH_DATA (scratch directory, default target/bench-data),
# BENCH_VENV (Python venv for embreex/trimesh/numpy, default target/bench-venv;
# created with pip if missing), BENCH_OUT (the report, default BENCHMARKS.md at the
# repository root), CARGO_TARGET_DIR, ROUNDS, REPEAT.
#
# The raw figures go to $BENCH_DATA/results.jsonl, one JSON object per line, with a
# last row tagged "run" that records the machine, the date and the versions. When
# the report is the repository's BENCHMARKS.md, the raw figures are also copied to
# bench/results.jsonl, the file BENCHMARKS.md is generated from, so
#   python3 bench/report.py bench/results.jsonl BENCHMARKS.md
# regenerates it later with the same figures and the same machine and date.
# CI does not run this; no test depends on timings.
set -euo pipefail

QUICK=0
EMBREE=1
for a in "$@"; do
  case "$a" in
    --quick) QUICK=1 ;;
    --no-embree) EMBREE=0 ;;
    *) echo "usage: bench/run.sh [--quick] [--no-embree]" >&2; exit 2 ;;
  esac
done

ROOT=$(cd "$(dirname "$0")/.." && pwd)
export CARGO_TARGET_DIR=${CARGO_TARGET_DIR:-$ROOT/target}
DATA=${BENCH_DATA:-$CARGO_TARGET_DIR/bench-data}
VENV=${BENCH_VENV:-$CARGO_TARGET_DIR/bench-venv}
OUT=$DATA/results.jsonl
REPORT=${BENCH_OUT:-$ROOT/BENCHMARKS.md}
mkdir -p "$DATA"
: > "$OUT"
STARTED=$(date -u '+%Y-%m-%d %H:%M')

if [ $QUICK = 1 ]; then
  ROUNDS=${ROUNDS:-2}; REPEAT=${REPEAT:-3}
  SPHERE_BIG=7; TERRAIN_N=300; SOUP_N=100000; CAM=512; NRAND=200000; NSTREAM=2000000
else
  ROUNDS=${ROUNDS:-3}; REPEAT=${REPEAT:-5}
  SPHERE_BIG=8; TERRAIN_N=708; SOUP_N=1000000; CAM=1024; NRAND=1000000; NSTREAM=10000000
fi

log() { echo "[bench $(date -u +%H:%M:%S)] $*" >&2; }
need_time() {
  if [ ! -x /usr/bin/time ]; then
    log "/usr/bin/time missing: trying apt-get install time"
    (apt-get install -y time >/dev/null 2>&1 || sudo apt-get install -y time >/dev/null 2>&1) || true
  fi
  [ -x /usr/bin/time ] || { echo "bench/run.sh needs /usr/bin/time (package 'time')" >&2; exit 1; }
}
need_time

log "building (the tuned profile: fat LTO, one codegen unit)"
(cd "$ROOT" && cargo build --profile tuned --quiet --bin raypick --example generate)
R=$CARGO_TARGET_DIR/tuned/raypick
G=$CARGO_TARGET_DIR/tuned/examples/generate
log "building (the default release profile, for the profile comparison)"
(cd "$ROOT" && cargo build --release --quiet --bin raypick)
RR=$CARGO_TARGET_DIR/release/raypick

PY=""
if [ $EMBREE = 1 ]; then
  if [ ! -x "$VENV/bin/python" ] || ! "$VENV/bin/python" -c "import embreex, trimesh, numpy" 2>/dev/null; then
    log "setting up $VENV (pip install embreex trimesh numpy)"
    (python3 -m venv "$VENV" && "$VENV/bin/pip" install -q embreex trimesh numpy) >&2 || true
  fi
  if "$VENV/bin/python" -c "import embreex, trimesh, numpy" 2>/dev/null; then
    PY=$VENV/bin/python
  else
    log "embreex unavailable: Embree columns will be empty"
  fi
fi

cd "$DATA"
log "generating scenes and rays in $DATA"
gen() { [ -s "$1" ] || "$G" "${@:2}"; }
gen sphere7.obj icosphere 7 sphere7.obj
gen sphere$SPHERE_BIG.obj icosphere $SPHERE_BIG sphere$SPHERE_BIG.obj
gen terrain$TERRAIN_N.obj terrain $TERRAIN_N terrain$TERRAIN_N.obj
gen soup$SOUP_N.obj soup $SOUP_N soup$SOUP_N.obj
gen cam_sphere$CAM.csv camera $CAM $CAM 0,0,3 0,0,0 45 cam_sphere$CAM.csv
gen cam_sphere$CAM.jsonl camera $CAM $CAM 0,0,3 0,0,0 45 cam_sphere$CAM.jsonl
gen cam_terrain$CAM.csv camera $CAM $CAM 0,1.1,1.9 0,0,0 50 cam_terrain$CAM.csv
gen rnd_sphere${SPHERE_BIG}_$NRAND.csv random $NRAND sphere$SPHERE_BIG.obj rnd_sphere${SPHERE_BIG}_$NRAND.csv
gen rnd_soup${SOUP_N}_$NRAND.csv random $NRAND soup$SOUP_N.obj rnd_soup${SOUP_N}_$NRAND.csv
gen pick.csv camera 2 2 0,0,3 0,0,0 45 pick.csv

emit() { # tag json-line
  python3 -c 'import json,sys; d=json.loads(sys.argv[2]); d["tag"]=sys.argv[1]; print(json.dumps(d))' "$1" "$2" >> "$OUT"
}

# ---- bench: raypick vs Embree, alternated -------------------------------------
CASES=(
  "sphere$SPHERE_BIG camera|sphere$SPHERE_BIG.obj|cam_sphere$CAM.csv"
  "sphere$SPHERE_BIG random|sphere$SPHERE_BIG.obj|rnd_sphere${SPHERE_BIG}_$NRAND.csv"
  "terrain camera|terrain$TERRAIN_N.obj|cam_terrain$CAM.csv"
  "soup random|soup$SOUP_N.obj|rnd_soup${SOUP_N}_$NRAND.csv"
  "sphere7 camera|sphere7.obj|cam_sphere$CAM.csv"
)
for c in "${CASES[@]}"; do
  IFS='|' read -r name mesh rays <<< "$c"
  for q in closest any; do
    for round in $(seq "$ROUNDS"); do
      # The SAH tree (`--build high`), the class of tree Embree builds by default;
      # and the tree `auto` picks for this many rays (`fastest` here).
      log "$name $q round $round: raypick"
      line=$("$R" bench "$mesh" --rays "$rays" --query $q --build high --repeat "$REPEAT" -q | tail -n 1)
      emit "bench|$name|$q|raypick" "$line"
      line=$("$R" bench "$mesh" --rays "$rays" --query $q --repeat "$REPEAT" -q | tail -n 1)
      emit "bench|$name|$q|raypick-auto" "$line"
      if [ -n "$PY" ]; then
        log "$name $q round $round: embree"
        line=$("$PY" "$ROOT/bench/embree_bench.py" "$mesh" "$rays" $q "$REPEAT" 2 | tail -n 1)
        emit "bench|$name|$q|embree" "$line"
      fi
    done
  done
done

# ---- the SIMD child test against the forced scalar fallback (same binary) -------
for round in $(seq "$ROUNDS"); do
  for simd in avx2 scalar; do
    line=$(RAYPICK_SIMD=$simd "$R" bench "sphere$SPHERE_BIG.obj" --rays "cam_sphere$CAM.csv" --repeat "$REPEAT" -q | tail -n 1)
    emit "simd|$simd" "$line"
  done
done

# ---- what the quick default release build costs in trace speed -----------------
for round in $(seq "$ROUNDS"); do
  for c in "sphere$SPHERE_BIG camera|sphere$SPHERE_BIG.obj|cam_sphere$CAM.csv" "soup random|soup$SOUP_N.obj|rnd_soup${SOUP_N}_$NRAND.csv"; do
    IFS='|' read -r name mesh rays <<< "$c"
    for prof in tuned release; do
      bin=$R; [ $prof = release ] && bin=$RR
      line=$("$bin" bench "$mesh" --rays "$rays" --build high --repeat "$REPEAT" -q | tail -n 1)
      emit "profile|$prof" "$(python3 -c 'import json,sys; d=json.loads(sys.argv[1]); d["case"]=sys.argv[2]; print(json.dumps(d))' "$line" "$name")"
    done
  done
done

# ---- build time by quality (1.3M sphere) and a pick ---------------------------
for round in $(seq "$ROUNDS"); do
  for b in fastest fast medium high; do
    line=$("$R" bench "sphere$SPHERE_BIG.obj" --rays pick.csv --build $b --repeat 1 -q | tail -n 1)
    emit "build|sphere$SPHERE_BIG|$b" "$line"
  done
  # A pick: load + (auto: fastest) build + 4 rays, as a whole process.
  /usr/bin/time -f '{"wall_s": %e, "rss_kb": %M}' -o time.json \
    "$R" cast "sphere$SPHERE_BIG.obj" --rays pick.csv -o pick_out.jsonl --stats -q 2> stats.json
  emit "pick|sphere$SPHERE_BIG" "$(python3 -c 'import json; a=json.load(open("time.json")); a.update(json.loads(open("stats.json").read().strip().splitlines()[-1])); print(json.dumps(a))')"
done

# ---- cast: CSV / JSONL in and out vs the Python user script --------------------
timed() { # tag command...  (whole process: wall and peak RSS, plus --stats if any)
  local tag=$1; shift
  /usr/bin/time -f '{"wall_s": %e, "rss_kb": %M}' -o time.json "$@" 2> stats.json > /dev/null
  emit "$tag" "$(python3 -c '
import json
a = json.load(open("time.json"))
for l in open("stats.json").read().strip().splitlines()[-1:]:
    try: a.update(json.loads(l))
    except ValueError: pass
print(json.dumps(a))')"
}
for round in $(seq "$ROUNDS"); do
  log "cast round $round"
  timed "cast|csv" "$R" cast sphere7.obj --rays cam_sphere$CAM.csv -o out.csv --stats -q
  timed "cast|csv-fields" "$R" cast sphere7.obj --rays cam_sphere$CAM.csv -o out_f.csv \
    --fields ray,hit,t,position,triangle --stats -q
  timed "cast|jsonl" "$R" cast sphere7.obj --rays cam_sphere$CAM.jsonl -o out.jsonl --stats -q
  if [ -n "$PY" ]; then
    timed "cast|python" "$PY" "$ROOT/bench/user_script.py" sphere7.obj cam_sphere$CAM.csv out_py.csv
  fi
done

# ---- memory: build + trace, and streaming 1M vs 10M rays -----------------------
for m in sphere7 sphere$SPHERE_BIG terrain$TERRAIN_N soup$SOUP_N; do
  /usr/bin/time -f '{"wall_s": %e, "rss_kb": %M}' -o time.json \
    "$R" bench $m.obj --random 10000 --repeat 1 -q > bench.json
  emit "rss|$m" "$(python3 -c 'import json; a=json.load(open("time.json")); a.update(json.loads(open("bench.json").read().strip().splitlines()[-1])); print(json.dumps(a))')"
done
for n in $((NSTREAM / 10)) $NSTREAM; do
  log "streaming $n rays"
  "$G" random $n sphere7.obj - | /usr/bin/time -f '{"wall_s": %e, "rss_kb": %M}' -o time.json \
    "$R" cast sphere7.obj --rays - --format csv -o /dev/null --stats -q 2> stats.json
  emit "stream|$n" "$(python3 -c 'import json; a=json.load(open("time.json")); a.update(json.loads(open("stats.json").read().strip().splitlines()[-1])); print(json.dumps(a))')"
done

# ---- report ---------------------------------------------------------------------
EMBREE_VERSION=""
[ -n "$PY" ] && EMBREE_VERSION=$("$PY" -c 'import importlib.metadata as m; print("embreex", m.version("embreex"), "trimesh", m.version("trimesh"), "numpy", m.version("numpy"))' 2>/dev/null || true)
# The facts of this run, so the report describes the machine and time of the
# figures however late it is regenerated.
python3 - "$OUT" "$STARTED" "$(date -u '+%Y-%m-%d %H:%M')" "$QUICK" "$ROUNDS" "$REPEAT" \
  "$("$R" --version)" "$(rustc --version)" "$EMBREE_VERSION" <<'PY'
import json, os, platform, subprocess, sys
out, start, end, quick, rounds, repeat, raypick, rustc, embree = sys.argv[1:10]
def lscpu(field):
    try:
        for l in subprocess.run(["lscpu"], capture_output=True, text=True).stdout.splitlines():
            if l.startswith(field + ":"):
                return l.split(":", 1)[1].strip()
    except OSError:
        pass
    return "?"
flags = lscpu("Flags").split()
try:
    loadavg = " ".join(open("/proc/loadavg").read().split()[:3])
except OSError:
    loadavg = None
run = {"tag": "run", "date_start": start, "date_end": end, "cpu": lscpu("Model name"),
       "logical_cpus": os.cpu_count(), "cores_per_socket": lscpu("Core(s) per socket"),
       "sockets": lscpu("Socket(s)"), "simd": [f for f in ["avx2", "fma", "avx512f"] if f in flags],
       "os": platform.platform(), "loadavg": loadavg, "quick": int(quick), "rounds": int(rounds),
       "repeat": int(repeat), "raypick": raypick, "rustc": rustc, "embree": embree}
with open(out, "a") as f:
    f.write(json.dumps(run) + "\n")
PY
RESULTS=$OUT
if [ "$(cd "$(dirname "$REPORT")" && pwd)/$(basename "$REPORT")" = "$ROOT/BENCHMARKS.md" ]; then
  # BENCHMARKS.md is always generated from bench/results.jsonl.
  RESULTS=$ROOT/bench/results.jsonl
  cp "$OUT" "$RESULTS"
fi
python3 "$ROOT/bench/report.py" "$RESULTS" "$REPORT" > /dev/null
log "wrote $REPORT (raw figures: $RESULTS)"
