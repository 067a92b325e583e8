#!/usr/bin/env python3
"""Tables and the 100M-vertex / 32-rank extrapolation of docs/scale-out.md from
the JSON reports of bench_scale_out.sh (argument: their folder). Writes
Markdown to stdout."""
import glob
import json
import os
import statistics
import subprocess
import sys


def load(folder):
    """{(operator, side, ranks): [report, ...]} from gridSIDE_npN_OPERATOR_rK.json."""
    runs = {}
    for path in glob.glob(os.path.join(folder, "grid*_np*_r*.json")):
        name = os.path.basename(path)[:-5]
        side, np_, op, _ = name[4:].split("_")
        with open(path) as f:
            runs.setdefault((op, int(side), int(np_[2:])), []).append(json.load(f))
    return runs


def fit(xs, ys):
    """Least-squares line y = a + b x."""
    n = len(xs)
    mx, my = sum(xs) / n, sum(ys) / n
    sxx = sum((x - mx) ** 2 for x in xs)
    b = sum((x - mx) * (y - my) for x, y in zip(xs, ys)) / sxx if sxx > 0 else 0.0
    return my - b * mx, b


def rows_of(runs):
    mib = 1024.0 * 1024.0
    rows, pts = [], {"mem": {}, "ghost": {}, "time": {}}
    for (op, side, np_), reps in sorted(runs.items()):
        r0 = reps[0]
        per_it = statistics.median(r["seconds"]["per_iteration"] for r in reps)
        ranks = r0["per_rank"]
        root_rss = statistics.median(r["per_rank"][0]["peak_rss_bytes"] for r in reps) / mib
        worker_rss = max((p["peak_rss_bytes"] for p in ranks[1:]), default=0) / mib
        rows.append((op, r0["vertices"], np_, len(reps), max(p["owned"] for p in ranks),
                     max(p["ghosts"] for p in ranks), max(p["ghost_columns"] for p in ranks),
                     per_it * 1e3, root_rss, worker_rss,
                     r0["seconds"]["assembly"] + r0["seconds"]["normal_equations"]))
        for p in ranks[1:]:
            pts["mem"].setdefault(op, []).append((p["owned"], p["peak_rss_bytes"] / mib))
        if np_ > 1:
            for p in ranks:
                pts["ghost"].setdefault(op, []).append((p["owned"] ** 0.5, p["ghost_columns"]))
        if np_ == 1:
            pts["time"].setdefault(op, []).append((r0["vertices"], per_it))
    return rows, pts


def print_table(rows):
    print("| operator | vertices | ranks | runs | owned (max) | ghost ring (max) | ghost columns "
          "(max) | ms / iteration | rank 0 peak MiB | other ranks peak MiB (max) | "
          "assembly + normal operator s |")
    print("|---|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|")
    for r in rows:
        print(f"| {r[0]} | {r[1]:,} | {r[2]} | {r[3]} | {r[4]:,} | {r[5]:,} | {r[6]:,} | "
              f"{r[7]:.1f} | {r[8]:.0f} | {r[9]:.0f} | {r[10]:.1f} |")


def print_converged(folder):
    conv = sorted(glob.glob(os.path.join(folder, "grid*_converged.json")))
    if not conv:
        return
    print("\nIterations to the default tolerance (rtol 1e-10, Jacobi, 2 ranks):\n")
    print("| vertices | iterations x / y / z |")
    print("|---:|---|")
    for path in conv:
        with open(path) as f:
            j = json.load(f)
        print(f"| {j['vertices']:,} | {' / '.join(str(i) for i in j['iterations'])} |")


def print_model(pts):
    owned = 100e6 / 32
    print("\n## Extrapolation to 100M vertices on 32 ranks\n")
    print(f"Each of 32 ranks owns {owned / 1e6:.3g}M vertices.\n")
    for op, mem in sorted(pts["mem"].items()):
        a, b = fit([p[0] for p in mem], [p[1] for p in mem])
        print(f"- {op}: memory of a rank (least-squares fit over the non-root ranks): {a:.0f} MiB "
              f"+ {b * 1024 * 1024:.0f} bytes per owned vertex -> {(a + b * owned) / 1024:.1f} GiB "
              "per rank")
    for op, gh in sorted(pts["ghost"].items()):
        c = sum(g / s for s, g in gh) / len(gh)
        g = c * owned ** 0.5
        exchanges = 2 if op == "shell" else 1
        print(f"- {op}: ghost columns {c:.1f} sqrt(owned) (measured mean) -> {g:,.0f} values, "
              f"{exchanges} exchange(s) per CG iteration: {exchanges * 8 * g / 1024:.0f} KiB per "
              "rank per iteration, plus two 8-byte allreductions")
    for op, tp in sorted(pts["time"].items()):
        n, t = max(tp)
        rate = t / n
        print(f"- {op}: time per CG iteration on one core at the largest measured size: "
              f"{rate * 1e9:.0f} ns per vertex -> {rate * owned * 1e3:.0f} ms per iteration per "
              "rank, if each rank has a core and its memory bandwidth (a shared, loaded 2-core "
              "machine: an upper bound)")


def print_dragon(folder):
    path = os.path.join(folder, "dragon_np2.json")
    if not os.path.exists(path):
        return
    with open(path) as f:
        j = json.load(f)
    print("\n## The Stanford dragon, `mpirun -np 2 fairmesh-mpi denoise`\n")
    print(f"{j['vertices']:,} welded vertices, {j['faces']:,} faces, lambda {j['lambda']:.4g} "
          f"(adaptive: noise sigma {j['noise_sigma']:.3g}), CG+{j['preconditioner']} "
          f"iterations {' / '.join(str(i) for i in j['iterations'])}, "
          f"{j['seconds']['total']:.1f} s wall on the shared machine.\n")
    print("| rank | owned | ghost ring | ghost columns of N | peak RSS MiB |")
    print("|---:|---:|---:|---:|---:|")
    for i, p in enumerate(j["per_rank"]):
        print(f"| {i} | {p['owned']:,} | {p['ghosts']:,} | {p['ghost_columns']:,} | "
              f"{p['peak_rss_bytes'] / 1048576:.0f} |")
    for name, label in (("dragon_cli.time", "`fairmesh denoise` (one process)"),
                        ("dragon_direct.time", "library denoise, CHOLMOD (the exact reference)")):
        t = os.path.join(folder, name)
        if os.path.exists(t):
            sec, kb = open(t).read().split()[-2:]
            print(f"\n{label}: {float(sec):.1f} s, peak RSS {int(kb) / 1024:.0f} MiB.", end="")
    print()
    cmp_path = os.path.join(folder, "dragon_compare.txt")
    if os.path.exists(cmp_path):
        lines = open(cmp_path).read().strip().splitlines()
        labels = ["fairmesh-mpi vs direct", "fairmesh-mpi vs `fairmesh denoise`",
                  "`fairmesh denoise` vs direct"]
        print("\n| comparison | result |")
        print("|---|---|")
        for label, line in zip(labels, lines):
            print(f"| {label} | {line} |")


def main():
    folder = sys.argv[1]
    rows, pts = rows_of(load(folder))
    cpu = subprocess.run(["sh", "-c", "grep -m1 'model name' /proc/cpuinfo | cut -d: -f2"],
                         capture_output=True, text=True).stdout.strip()
    print("# Scale-out benchmark: fairmesh-mpi on generated grids\n")
    print("Generated by `tools/mpi/bench/bench_scale_out.sh` (see docs/scale-out.md for the model).")
    print(f"Machine: {cpu}, 2 cores shared with other jobs (noisy); N = 4 is oversubscribed.")
    print("`fairmesh-mpi fair grid:SxS - --lambda 0.3 --fixed-iterations 20 [--matrix-free]`")
    print("(Jacobi-CG, uniform Laplacian + face rows, fixed border); operator `assembled` = A^T A")
    print("by MatTransposeMatMult, `shell` = matrix-free A^T (A p). Time per CG iteration = solve")
    print("time / iterations (median of the runs), memory = peak RSS. Rank 0 also holds the whole")
    print("mesh while it distributes it (read and scatter), so the memory of the distributed solve")
    print("is the other ranks' column. With 1 run per configuration on a machine other jobs")
    print("load, times per iteration vary by 2-4x between runs (the same 1M configuration measured")
    print("58 and 214 ms); memory and ghost sizes are exact. Open MPI ran with")
    print("OMPI_MCA_mpi_yield_when_idle=1.\n")
    print_table(rows)
    skipped = os.path.join(folder, "skipped.txt")
    if os.path.exists(skipped):
        with open(skipped) as f:
            left = [line.split() for line in f if line.strip()]
        if left:
            print("\nNot run (FAIRMESH_SCALE_SKIP: the machine's 23 GiB do not hold them, from the "
                  "memory per vertex of the smaller sizes): " +
                  ", ".join(f"{op} {int(side) ** 2:,} vertices on {np_} ranks"
                            for op, side, np_ in left) + ".")
    print_converged(folder)
    print_model(pts)
    print_dragon(folder)


if __name__ == "__main__":
    main()
