#!/usr/bin/env bash
# summary.sh OUTDIR T0 T1 JOBID...: OUTDIR/summary.json after mg-slurm's jobs (mg-run's
# summary plus the jobs): each task's wall time (its own clock, OUTDIR/slurm/times), each stage's
# peak RSS (its --stats), and the scheduler's overhead: the wall time from submission (T0) to the
# end (T1) minus the stages' spans (first task's start to last task's end, one stage after the
# other): the time spent submitting, waiting for a dependency to be seen, starting jobs, polling.
set -euo pipefail
out=$1 t0=$2 t1=$3
shift 3
python3 - "$out" "$t0" "$t1" "$@" <<'PY'
import glob, json, os, re, sys
out, t0, t1 = sys.argv[1], float(sys.argv[2]), float(sys.argv[3])
def load(path):
    try:
        with open(path) as f: return json.load(f)
    except (OSError, ValueError): return None
tasks, stage_wall = {}, {}
for path in sorted(glob.glob(os.path.join(out, "slurm", "times", "*"))):
    name = os.path.basename(path)
    start, end, job = (open(path).read().split() + ["", "", ""])[:3]
    tasks[name] = {"start": float(start), "end": float(end), "job": job,
                   "wall_s": float(end) - float(start)}
stages = {"emit": "emit", "chain": "chain", "tile": "tile", "assemble": "assemble"}
times = {}
critical = 0.0
for key, label in [("emit", "emit_s"), ("chain", "layers_s"), ("tile", "render_s"),
                   ("assemble", "assemble_s")]:
    mine = [t for n, t in tasks.items() if n.split(".")[0] == key and t["end"] >= t0]
    # The stage's span: its first task's start to its last task's end (tasks may wait for CPUs).
    span = max((t["end"] for t in mine), default=0.0) - min((t["start"] for t in mine), default=0.0)
    times[label] = span
    times[label.replace("_s", "_longest_task_s")] = max((t["wall_s"] for t in mine), default=0.0)
    times[label.replace("_s", "_task_sum_s")] = sum(t["wall_s"] for t in mine)
    critical += span
times["total_s"] = t1 - t0
peaks = {}
for path in sorted(glob.glob(os.path.join(out, "shards", "emit.*.json"))):
    d = load(path)
    if d: peaks["mg-emit shard " + path.split(".")[-2]] = d.get("peak_rss_bytes")
for path in sorted(glob.glob(os.path.join(out, "layer[0-9]*.json"))):
    d = load(path)
    if d: peaks["mg-layer " + str(int(re.sub(r"\D", "", os.path.basename(path))))] = d.get("peak_rss_bytes")
for path in sorted(glob.glob(os.path.join(out, "tiles", "render.*.json"))):
    d = load(path)
    if d: peaks["mg-render tile " + path.split(".")[-2]] = d.get("peak_rss_bytes")
d = load(os.path.join(out, "render.json"))
if d: peaks["mg-render --assemble"] = d.get("peak_rss_bytes")
layers = sorted(os.path.basename(p) for p in glob.glob(os.path.join(out, "layer[0-9]*.mglayer")))
params = open(os.path.join(out, "slurm", "params")).read()
def param(name):
    m = re.search(r"declare -- %s=\"?([^\"\n]*)\"?" % name, params)
    return m.group(1) if m else ""
summary = {
    "scene": param("scene"), "photons": int(param("photons") or 0), "gather": param("gather"),
    "shards": int(param("shards") or 0), "tiles": int(param("tiles") or 0),
    "times": times,
    "scheduler": {"wall_s": t1 - t0, "stages_s": critical,
                  "overhead_s": (t1 - t0) - critical, "jobs": sys.argv[4:]},
    "sizes": {"layers": len(layers),
              "layer_files_bytes": sum(os.path.getsize(os.path.join(out, l)) for l in layers),
              "image_exr_bytes": os.path.getsize(os.path.join(out, "image.exr"))},
    "layer_files": [os.path.join(out, l) for l in layers],
    "peak_rss_bytes": peaks,
    "tasks": {n: {"job": t["job"], "wall_s": t["wall_s"]} for n, t in sorted(tasks.items())
              if t["end"] >= t0},
}
with open(os.path.join(out, "summary.json.tmp"), "w") as f:
    json.dump(summary, f, indent=2)
    f.write("\n")
os.replace(os.path.join(out, "summary.json.tmp"), os.path.join(out, "summary.json"))
print(json.dumps(summary["times"]), json.dumps(summary["scheduler"]))
PY
