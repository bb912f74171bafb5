"""The sweep runner's cost, measured; prints one JSON line (results/benchmarks/sweeps.jsonl).

    python -m grounding_lab.bench_sweep [--sweep quick|default] [--overhead-tasks 6]

- the evidence sweep (scripts/reproduce.sh's tasks, --sweep quick: the CI size) on a local Ray
  with 1 worker and with 2, and on a two-node cluster (local_cluster.py: a head and a second node
  of 1 CPU each, separate processes); its wall time each way, and whether the 2-worker and the
  2-node results equal the 1-worker run's to the number;
- Ray's overhead per task: seed groups of a 1-epoch training on 1 worker, one after another; the
  sweep's wall time less Ray's start, less each task's own main(), shared out per task, beside
  the evidence sweep's mean task time.

It runs under the portable environment (icub_sim.portable), starting itself again when needed,
like every results run. Each sweep writes into a fresh temporary folder: nothing is skipped.
"""
import argparse
import json
import os
import sys
import tempfile
import time
from datetime import datetime
from pathlib import Path

from icub_sim.portable import is_portable, portable_environ

from . import provenance, sweep, verify
from .local_cluster import LocalCluster


def timed_sweep(tasks, out, **ray):
    t0 = time.perf_counter()
    result = sweep.run(tasks, out, log=lambda m: print(m, file=sys.stderr, flush=True), **ray)
    return time.perf_counter() - t0, result


def same_figures(a, b):
    """Every evidence part file of b equals a's, to the number (verify's rule; timings skipped)."""
    files = sorted(p.name for p in Path(a).glob("evidence_*.json"))
    for name in files:
        got = verify.compare(json.loads((Path(a) / name).read_text()), json.loads((Path(b) / name).read_text()),
                             exact=True)
        if got["differ"] or got["missing"]:
            return False
    return bool(files)


def machine():
    load = os.getloadavg()[0]
    return {"cores": os.cpu_count(), "load": round(load, 1)}


def main(argv=None):
    p = argparse.ArgumentParser(description="the sweep runner's wall time with 1 and 2 workers and 2 nodes, and "
                                "Ray's overhead per task; one JSON line")
    p.add_argument("--sweep", choices=("quick", "default"), default="quick",
                   help="the evidence sweep's size (default: about an hour per run on 2 cores)")
    p.add_argument("--overhead-tasks", type=sweep.positive, default=6)
    p.add_argument("--data", default="data/dataset_v1.json")
    a = p.parse_args(argv)
    if not Path(a.data).is_file():
        p.exit(2, f"{p.prog}: data set {a.data} does not exist\n")
    if not is_portable():
        os.execve(sys.executable, [sys.executable, "-m", "grounding_lab.bench_sweep", *sys.argv[1:]],
                  portable_environ())
    quick = a.sweep == "quick"
    tasks = sweep.evidence_tasks(quick, a.data)
    scratch = Path(tempfile.mkdtemp(prefix="bench-sweep-"))
    walls, runs = {}, {}
    for variant, ray in (("workers_1", {"workers": 1}), ("workers_2", {"workers": 2})):
        walls[variant], runs[variant] = timed_sweep(tasks, scratch / variant, **ray)
    cluster = LocalCluster(nodes=2, cpus=1)
    try:
        walls["nodes_2"], runs["nodes_2"] = timed_sweep(tasks, scratch / "nodes_2", address=cluster.address)
    finally:
        cluster.stop()
    task_s = [r["main_seconds"] for r in runs["workers_1"].records]
    small = sweep.train_tasks(a.overhead_tasks, 1, 1, a.data)
    wall, small_run = timed_sweep(small, scratch / "overhead", workers=1)
    main_s = sum(r["main_seconds"] for r in small_run.records)
    overhead = (small_run.timing["tasks_s"] - main_s) / len(small)
    figures = {
        "sweep": a.sweep, "tasks": len(tasks),
        "wall_s": {k: round(v, 1) for k, v in walls.items()},
        "speedup_2_workers": round(walls["workers_1"] / walls["workers_2"], 2),
        "speedup_2_nodes": round(walls["workers_1"] / walls["nodes_2"], 2),
        "equal_to_1_worker": {k: same_figures(scratch / "workers_1", scratch / k) for k in ("workers_2", "nodes_2")},
        "ray_start_s": {k: round(r.timing["ray_start_s"], 1) for k, r in runs.items()},
        "task_s": {"mean": round(sum(task_s) / len(task_s), 1), "min": round(min(task_s), 1),
                   "max": round(max(task_s), 1)},
        "overhead_per_task_s": round(overhead, 2),
        "overhead_share_of_mean_task": round(overhead / (sum(task_s) / len(task_s)), 3),
        "overhead_tasks": len(small), "overhead_task_main_s": round(main_s / len(small), 2),
    }
    print(json.dumps({"date": datetime.now().isoformat(timespec="seconds"), "commit": provenance.code_commit(),
                      "machine": machine(), "command": "python -m grounding_lab.bench_sweep"
                      + ("" if quick else " --sweep default"),
                      "variant": f"evidence sweep {a.sweep}; local Ray 1 and 2 workers, 2 nodes of 1 CPU",
                      "figures": figures}))
    return 0


if __name__ == "__main__":
    sys.exit(main())
