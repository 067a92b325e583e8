#!/usr/bin/python3
"""fairmesh against the tools users would pick instead, side by side.

Runs every job's contestants alternately, each round starting with the next one
(A B, B A, A B ..., or A B C, B C A, C A B with --baseline: whichever runs first
after another process's exit does not always get the same one), whole processes from read to write, each under /usr/bin/time -v
for the wall clock and the peak resident memory, and writes a Markdown table
(docs/benchmarks/peers.md by default) with medians, ratios, bytes per vertex,
the machine and its load.

Peers (Debian 12 packages, not needed by the tests):
  denoise   MeshLab 2020.09 Taubin smoothing, 10 steps (lambda 0.5, mu -0.53):
            xvfb-run -a meshlabserver -i in.ply -o out.ply -s taubin10.mlx
  simplify  gltfpack 0.18: gltfpack -i in.glb -o out.glb -si 0.05 -noq
Install them with --install (apt-get install meshlab xvfb gltfpack) or by hand.

Inputs come from --data (the shared data folder, see its README): noisy copies
(fairmesh noise --sigma 0.2 --seed 1) of ChineseDragon-10kv, armadillo,
bunny00 and the Stanford dragon, a 100k-vertex dragon (fairmesh simplify) and
1M/4M-vertex dragons (fairmesh subdivide); they are made once in --work.

--baseline BIN adds a second fairmesh build (e.g. main's) to every job: its
speed-up and the largest deviation of its outputs from this build's
(fairmesh compare, relative to the bounding-box diagonal) go into the table.

Example:
  tools/bench/bench_peers.py --fairmesh build/release/tools/fairmesh \\
      --data DATA_DIR --runs 3 --out docs/benchmarks/peers.md
"""

import argparse
import datetime
import json
import os
import platform
import re
import shutil
import statistics
import subprocess
import sys
from pathlib import Path

TAUBIN10_MLX = """<!DOCTYPE FilterScript>
<FilterScript>
 <filter name="Taubin Smooth">
  <Param type="RichFloat" value="0.5" name="lambda"/>
  <Param type="RichFloat" value="-0.53" name="mu"/>
  <Param type="RichInt" value="10" name="stepSmoothNum"/>
  <Param type="RichBool" value="false" name="Selected"/>
 </filter>
</FilterScript>
"""

# Denoise inputs: name -> (vertices, how to make the clean mesh).
SIZES = ["10k", "26k", "37k", "100k", "437k", "1M", "4M"]
DEFAULT_SIZES = ["10k", "26k", "37k", "100k", "437k", "1M"]


def parse_args():
    p = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    p.add_argument("--fairmesh", default="build/release/tools/fairmesh")
    p.add_argument("--baseline", help="a second fairmesh binary (before/after in the same run)")
    p.add_argument("--baseline-jobs", default="denoise,simplify,simplify-quality,improve,full",
                   help="the jobs that run the baseline too (comma-separated)")
    p.add_argument("--data", required=True,
                   help="the data folder with meshes/scan (bunny, dragon, ...); not in the repository")
    p.add_argument("--work", default="/tmp/fairmesh-bench-peers", help="inputs and outputs")
    p.add_argument("--runs", type=int, default=3)
    p.add_argument("--heavy-runs", type=int,
                   help="runs of the slow jobs (simplify, improve, full; default --runs)")
    p.add_argument("--out", default="docs/benchmarks/peers.md")
    p.add_argument("--jobs", default="denoise,simplify,simplify-quality,improve,full",
                   help="comma-separated: denoise, simplify, simplify-quality, improve, full")
    p.add_argument("--sizes", default=",".join(DEFAULT_SIZES),
                   help="denoise sizes, of " + ",".join(SIZES))
    p.add_argument("--install", action="store_true", help="apt-get install the peers first")
    return p.parse_args()


def log(msg):
    print(msg, file=sys.stderr, flush=True)


def run(cmd, **kw):
    """Runs cmd (list), raising with its stderr on failure."""
    r = subprocess.run(cmd, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, **kw)
    if r.returncode != 0:
        raise RuntimeError(f"{' '.join(map(str, cmd))} failed ({r.returncode}):\n{r.stderr[-2000:]}")
    return r.stdout


def timed(cmd, work):
    """Wall seconds and peak RSS (bytes) of cmd under /usr/bin/time -v."""
    tf = work / "time.txt"
    run(["/usr/bin/time", "-v", "-o", str(tf)] + [str(c) for c in cmd])
    text = tf.read_text()
    wall = re.search(r"Elapsed \(wall clock\) time.*: (\S+)", text).group(1)
    parts = [float(x) for x in wall.split(":")]
    seconds = sum(x * 60 ** i for i, x in enumerate(reversed(parts)))
    rss = int(re.search(r"Maximum resident set size \(kbytes\): (\d+)", text).group(1)) * 1024
    return seconds, rss


# ---------------------------------------------------------------- inputs


class Inputs:
    """The benchmark's input files, made once in the work folder."""

    def __init__(self, fm, data, work):
        self.fm, self.data, self.work = fm, Path(data), work
        self.scan = self.data / "meshes" / "scan"

    def _make(self, name, cmd):
        out = self.work / name
        if not out.exists():
            log(f"making {out}")
            tmp = out.with_name("tmp-" + out.name)
            run([self.fm, "-q"] + [str(c) for c in cmd(tmp)])
            tmp.rename(out)
        return out

    def dragon(self):
        return self._make("dragon.ply", lambda o: ["convert", self.scan / "dragon_vrip.ply.gz", o])

    def dragon_glb(self):
        return self._make("dragon.glb", lambda o: ["convert", self.dragon(), o])

    def dragon_ratio(self, name, ratio):
        return self._make(name, lambda o: ["simplify", self.dragon(), o, "--ratio", str(ratio)])

    def subdivided(self, name, src):
        return self._make(name, lambda o: ["subdivide", src, o, "--levels", "1",
                                           "--mode", "refined"])

    def clean(self, size):
        if size == "10k":
            return self.scan / "ChineseDragon-10kv.off"
        if size == "26k":
            return self.scan / "armadillo.off"
        if size == "37k":
            return self.scan / "bunny00.off"
        if size == "100k":
            return self.dragon_ratio("dragon-100k.ply", 100000 / 437645)
        if size == "437k":
            return self.dragon()
        if size == "1M":
            return self.subdivided("dragon-1M.ply", self.dragon_ratio("dragon-250k.ply",
                                                                      250000 / 437645))
        if size == "4M":
            return self.subdivided("dragon-4M.ply", self.clean("1M"))
        raise ValueError(f"unknown size {size}")

    def noisy(self, size):
        return self._make(f"noisy-{size}.ply",
                          lambda o: ["noise", self.clean(size), o, "--sigma", "0.2", "--seed", "1"])

    def improve_150k(self):
        return self.dragon_ratio("dragon-150kf.ply", 75000 / 437645)

    def character(self):
        return self.scan / "ChineseDragon-10kv.off"


def vertex_count(fm, path):
    """Vertices of a mesh file (fairmesh compare of the file with itself)."""
    r = json.loads(run([fm, "compare", path, path, "--json", "--samples", "0"]))
    return int(r["meshes"][0]["a"]["vertices"])


# ---------------------------------------------------------------- jobs


class Contestant:
    def __init__(self, name, cmd, out):
        self.name, self.cmd, self.out = name, cmd, out
        self.seconds, self.rss = [], []

    def median_s(self):
        return statistics.median(self.seconds)

    def peak(self):
        return max(self.rss)


def fairmesh_contestants(args, job, tag, sub, out_ext):
    """This build (and the baseline, for the --baseline-jobs) running `sub(out)`."""
    work = args.work_path
    bins = [("fairmesh", args.fairmesh)]
    if args.baseline and job in args.baseline_jobs.split(","):
        bins.append(("fairmesh (baseline)", args.baseline))
    out = []
    for i, (name, binary) in enumerate(bins):
        o = work / f"out-{tag}-{i}{out_ext}"
        out.append(Contestant(name, [binary, "-q"] + sub(o), o))
    return out


def run_job(args, job):
    """Alternates the contestants, args.runs rounds (args.heavy_runs for heavy jobs), round r
    starting with contestant r (mod their number)."""
    runs = args.heavy_runs if job.get("heavy") and args.heavy_runs else args.runs
    cs = job["contestants"]
    for r in range(runs):
        for c in cs[r % len(cs):] + cs[:r % len(cs)]:
            s, m = timed(c.cmd, args.work_path)
            c.seconds.append(s)
            c.rss.append(m)
            log(f"  {job['name']} run {r + 1}: {c.name} {s:.3f} s {m / 2**20:.0f} MB")


def deviation(fm, a, b):
    """Largest vertex displacement of b from a, relative to the diagonal (same connectivity),
    or the two-sided Hausdorff distance otherwise."""
    r = json.loads(run([fm, "compare", a, b, "--json", "--samples", "0"]))["meshes"][0]
    if r.get("same_connectivity"):
        return r["connectivity"]["displacement_max_relative"]
    return r["distance"]["hausdorff_relative"]


def quality(fm, ref, b):
    """Hausdorff distance to the input (relative) and share of triangles under 30 degrees."""
    r = json.loads(run([fm, "compare", ref, b, "--json"]))["meshes"][0]
    return r["distance"]["hausdorff_relative"], r["b"]["quality"]["share_min_angle_below_30"]


def denoise_jobs(args, inputs):
    mlx = args.work_path / "taubin10.mlx"
    mlx.write_text(TAUBIN10_MLX)
    jobs = []
    for size in args.sizes.split(","):
        src = inputs.noisy(size)
        ml_out = args.work_path / f"out-denoise-{size}-meshlab.ply"
        cs = fairmesh_contestants(args, "denoise", f"denoise-{size}", lambda o, s=src: ["denoise", s, o],
                                  ".ply")
        cs.append(Contestant("MeshLab Taubin 10",
                             ["xvfb-run", "-a", "meshlabserver", "-i", src, "-o", ml_out, "-s", mlx],
                             ml_out))
        jobs.append({"name": f"denoise {size}", "input": src,
                     "vertices": vertex_count(args.fairmesh, src),
                     "what": f"denoise noisy {size} ({src.name})", "target_ratio": 0.5,
                     "target_bytes_per_vertex": 400, "contestants": cs})
    return jobs


def simplify_jobs(args, inputs, quality_too):
    glb = inputs.dragon_glb()
    nv = vertex_count(args.fairmesh, glb)
    jobs = []
    variants = [("simplify", [], 2.0)]
    if quality_too:
        variants.append(("simplify --quality --improve", ["--quality", "--improve"], 5.0))
    for label, extra, target in variants:
        tag = "simplify" + ("-q" if extra else "")
        cs = fairmesh_contestants(
            args, "simplify-quality" if extra else "simplify", tag, lambda o, e=extra: ["simplify", glb, o, "--ratio", "0.05"] + e, ".glb")
        gp_out = args.work_path / f"out-{tag}-gltfpack.glb"
        cs.append(Contestant("gltfpack -si 0.05 -noq",
                             ["gltfpack", "-i", glb, "-o", gp_out, "-si", "0.05", "-noq"], gp_out))
        jobs.append({"name": label, "input": glb, "vertices": nv, "quality": True, "heavy": True,
                     "what": f"{label} dragon.glb to 5 %", "target_ratio": target,
                     "contestants": cs})
    return jobs


def solo_jobs(args, inputs, names):
    jobs = []
    if "improve" in names:
        src = inputs.improve_150k()
        cs = fairmesh_contestants(args, "improve", "improve", lambda o: ["improve", src, o], ".ply")
        jobs.append({"name": "improve 150k faces", "input": src,
                     "vertices": vertex_count(args.fairmesh, src),
                     "what": f"improve {src.name} (150k faces)", "target_seconds": 3.0,
                     "heavy": True,
                     "contestants": cs})
    if "full" in names:
        src = inputs.character()
        pipeline = Path(__file__).resolve().parents[2] / "samples" / "pipelines" / "full.json"
        cs = fairmesh_contestants(args, "full", "full", lambda o: ["run", pipeline, src, o], ".ply")
        jobs.append({"name": "run full.json", "input": src,
                     "vertices": vertex_count(args.fairmesh, src),
                     "what": f"run full.json on {src.name} (20k triangles)",
                     "target_seconds": 10.0, "target_mb": 500, "heavy": True,
                     "contestants": cs})
    return jobs


# ---------------------------------------------------------------- report


def machine():
    cpu = "unknown CPU"
    for line in Path("/proc/cpuinfo").read_text().splitlines():
        if line.startswith("model name"):
            cpu = line.split(":", 1)[1].strip()
            break
    mem = 0
    for line in Path("/proc/meminfo").read_text().splitlines():
        if line.startswith("MemTotal"):
            mem = int(line.split()[1]) / 2**20
    return f"{cpu}, {os.cpu_count()} logical cores, {mem:.0f} GiB RAM, {platform.platform()}"


def load():
    return " ".join(Path("/proc/loadavg").read_text().split()[:3])


def verdict(job, fm, peer):
    parts = []
    if peer and "target_ratio" in job:
        ok = fm.median_s() <= job["target_ratio"] * peer.median_s()
        parts.append(f"time ≤ {job['target_ratio']}× peer: {'yes' if ok else 'no'}")
    if "target_bytes_per_vertex" in job:
        ok = fm.peak() / job["vertices"] <= job["target_bytes_per_vertex"]
        parts.append(f"≤ {job['target_bytes_per_vertex']} B/vertex: {'yes' if ok else 'no'}")
    if "target_seconds" in job:
        ok = fm.median_s() <= job["target_seconds"]
        parts.append(f"≤ {job['target_seconds']:g} s: {'yes' if ok else 'no'}")
    if "target_mb" in job:
        ok = fm.peak() <= job["target_mb"] * 2**20
        parts.append(f"≤ {job['target_mb']} MB: {'yes' if ok else 'no'}")
    return "; ".join(parts)


def job_rows(args, job):
    cs = job["contestants"]
    fm = cs[0]
    base = next((c for c in cs if c.name == "fairmesh (baseline)"), None)
    peer = next((c for c in cs if not c.name.startswith("fairmesh")), None)
    row = [job["what"], f"{job['vertices']}", f"{fm.median_s():.3f}", f"{fm.peak() / 2**20:.0f}",
           f"{fm.peak() / job['vertices']:.0f}"]
    if peer:
        row += [peer.name, f"{peer.median_s():.3f}", f"{peer.peak() / 2**20:.0f}",
                f"{fm.median_s() / peer.median_s():.2f}×", f"{fm.peak() / peer.peak():.2f}×"]
    else:
        row += ["—", "", "", "", ""]
    if base:
        dev = deviation(args.fairmesh, base.out, fm.out)
        row += [f"{base.median_s():.3f}", f"{base.median_s() / fm.median_s():.2f}×",
                f"{base.peak() / 2**20:.0f}", f"{dev:.1e}"]
    elif args.baseline:
        row += ["", "", "", ""]
    row.append(verdict(job, fm, peer))
    return row


def quality_rows(args, job):
    rows = []
    for c in job["contestants"]:
        h, q = quality(args.fairmesh, job["input"], c.out)
        rows.append(f"| {job['what']} | {c.name} | {100 * h:.3f} % | {100 * q:.1f} % |")
    return rows


def write_report(args, jobs, load_start, load_end, started):
    head = ["job", "V", "fairmesh s", "MB", "B/vertex", "peer", "peer s", "peer MB",
            "time ratio", "memory ratio"]
    if args.baseline:
        head += ["baseline s", "speed-up", "baseline MB", "deviation from baseline"]
    head.append("targets (issue #22)")
    lines = [
        "# fairmesh against its peers",
        "",
        f"Generated by `tools/bench/bench_peers.py {' '.join(sys.argv[1:])}` on {started}.",
        "",
        f"Machine: {machine()}; load average {load_start} at the start, {load_end} at the end "
        "(the machine is shared: compare ratios within the table, which were measured "
        "in the same run, contestants alternating, each round starting with the next one).",
        "",
        f"Whole processes, read to write; times are medians of {args.runs} runs "
        f"({args.heavy_runs or args.runs} for simplify, improve and full.json; wall clock, "
        "seconds), memory is the largest peak resident set size of the runs "
        "(`/usr/bin/time -v`; for MeshLab the largest process of `xvfb-run`, i.e. "
        "meshlabserver). Ratios are fairmesh / peer (below 1: fairmesh is faster or leaner).",
        "",
        "Peers: MeshLab 2020.09 (`xvfb-run -a meshlabserver -i in.ply -o out.ply -s "
        "taubin10.mlx`, Taubin smoothing λ 0.5, μ −0.53, 10 steps) and gltfpack 0.18 "
        "(`gltfpack -i in.glb -o out.glb -si 0.05 -noq`). fairmesh runs with its defaults "
        "(`fairmesh denoise in.ply out.ply`, `fairmesh simplify in.glb out.glb --ratio 0.05`).",
        "",
        "| " + " | ".join(head) + " |",
        "|" + "|".join("---" if i in (0, 5, len(head) - 1) else "---:" for i in range(len(head)))
        + "|",
    ]
    for job in jobs:
        lines.append("| " + " | ".join(job_rows(args, job)) + " |")
    if args.baseline:
        lines += ["", "*deviation from baseline*: largest vertex displacement between this "
                  "build's and the baseline's output relative to the bounding-box diagonal "
                  "(same connectivity), else their two-sided Hausdorff distance."]
    qjobs = [j for j in jobs if j.get("quality")]
    if qjobs:
        lines += ["", "## Simplification quality", "",
                  "Against the input (`fairmesh compare in.glb out.glb`): two-sided Hausdorff "
                  "distance relative to the bounding-box diagonal, share of triangles with a "
                  "minimum angle under 30°.", "",
                  "| job | tool | Hausdorff | triangles < 30° |", "|---|---|---:|---:|"]
        for job in qjobs:
            lines += quality_rows(args, job)
    Path(args.out).parent.mkdir(parents=True, exist_ok=True)
    Path(args.out).write_text("\n".join(lines) + "\n")
    log(f"wrote {args.out}")


def check_tools(args):
    if args.install:
        subprocess.run(["apt-get", "install", "-y", "meshlab", "xvfb", "gltfpack"], check=True)
    missing = [t for t in ("meshlabserver", "xvfb-run", "gltfpack") if not shutil.which(t)]
    if missing:
        sys.exit(f"bench_peers: missing {', '.join(missing)}: apt-get install meshlab xvfb gltfpack "
                 "(or run with --install)")
    if not Path("/usr/bin/time").exists():
        sys.exit("bench_peers: /usr/bin/time missing: apt-get install time")


def main():
    args = parse_args()
    check_tools(args)
    args.fairmesh = str(Path(args.fairmesh).resolve())
    if args.baseline:
        args.baseline = str(Path(args.baseline).resolve())
    args.work_path = Path(args.work)
    args.work_path.mkdir(parents=True, exist_ok=True)
    inputs = Inputs(args.fairmesh, args.data, args.work_path)
    names = args.jobs.split(",")
    jobs = []
    if "denoise" in names:
        jobs += denoise_jobs(args, inputs)
    if "simplify" in names or "simplify-quality" in names:
        jobs += simplify_jobs(args, inputs, "simplify-quality" in names)
    jobs += solo_jobs(args, inputs, names)
    started = datetime.datetime.now(datetime.timezone.utc).strftime("%Y-%m-%d %H:%M UTC")
    load_start = load()
    for job in jobs:
        log(job["name"])
        run_job(args, job)
    write_report(args, jobs, load_start, load(), started)


if __name__ == "__main__":
    main()
