"""Experiments as tasks on Ray: one runner for every sweep, on a laptop or a lab cluster.

    python -m grounding_lab.sweep evidence --out runs/quick --quick [--address ADDR|auto] [--workers N]
    python -m grounding_lab.sweep generalise --out runs/generalise_quick --quick [--growth-sizes 12,24]
    python -m grounding_lab.sweep train --out runs/sweep_smoke --seed-groups 4 --seeds 2 --max-epochs 40

A task is one training-and-evaluation unit over its seeds (a preset, a perturbation, a model on a
lexicon): one module's main(argv), writing under its own output folder (sweep_task.py). The fused
engine still trains all of a task's seeds in one call. Each task runs in a fresh worker process
(max_calls=1), as the parts once ran in processes of their own: no state of one task (the build
variable, a cached generator) reaches another, so no result depends on which worker ran what.

By default the runner starts a local Ray with one worker per core; --address joins a running
cluster. Finished tasks are kept in OUT/runs/tasks (task_cache.py): a sweep started again skips
them. A task whose worker or node dies is retried elsewhere (RETRIES). Ctrl-C cancels what runs,
says what is finished, and shuts down the local Ray it started.
"""
import argparse
import os
import signal
import sys
import tempfile
import time
from dataclasses import dataclass, field
from pathlib import Path

from . import sweep_task, task_cache

RETRIES = 3                  # a task whose worker or node died runs again, up to this many times
TASK_FOLDER = "runs/tasks"   # under OUT: the cache of finished tasks (runs/ is never committed)
MAX_TEMP_BASE = 32           # characters of the local Ray's temporary folder's parent


@dataclass(frozen=True)
class Task:
    name: str                # unique in its sweep: the progress lines, the cache entry's folder
    module: str              # its main(argv) does the work
    argv: tuple              # sweep_task.OUT stands for the task's output folder
    inputs: tuple = field(default=())   # files it reads (relative to the working directory): in the key
    after: tuple = field(default=())    # names of earlier tasks whose files it reads
    given: tuple = field(default=())    # those files or folders (relative to OUT), handed to it


@dataclass
class SweepRun:
    records: list            # per task, in task order: where it ran, its seconds (task_cache's task.json)
    timing: dict             # ray_start_s, tasks_s (submission to the last result): this run's, 0 when all skipped


class SweepStopped(Exception):
    pass


def _ray():
    try:
        import ray
    except ImportError:
        raise SystemExit("sweep: Ray is not installed (bash scripts/setup.sh installs it)")
    return ray


def connect(address=None, workers=None):
    """A local Ray (workers CPUs, its files in a private temporary folder) or a running cluster.
    -> (ray, the local instance's temporary folder or None)."""
    ray = _ray()
    opts = dict(include_dashboard=False, log_to_driver=False, configure_logging=False)
    if address:
        ray.init(address=address, **opts)
        return ray, None
    # Ray's sockets live in TEMP/session_<date>/sockets/: AF_UNIX paths end at 107 bytes, so a long
    # TMPDIR (a test's folder) gives way to /tmp
    base = tempfile.gettempdir()
    temp = tempfile.mkdtemp(prefix="grounding-ray-", dir=base if len(base) <= MAX_TEMP_BASE else "/tmp")
    ray.init(num_cpus=workers or os.cpu_count(), _temp_dir=temp, object_store_memory=256 << 20, **opts)
    return ray, temp


class Progress:
    """done / running / left with an ETA: tqdm on a terminal, one plain line per change in a log."""

    def __init__(self, total, skipped, slots, log):
        from tqdm import tqdm
        self.total, self.slots, self.t0, self.log = total, slots, time.perf_counter(), log
        self.done = self.skipped = skipped
        self.tty = sys.stderr.isatty()
        self.bar = tqdm(total=total, initial=skipped, unit="task", file=sys.stderr, disable=not self.tty)
        self.format_meter = tqdm.format_meter

    def update(self, done_now=0):
        self.done += done_now
        left = self.total - self.done
        running = min(left, self.slots)
        text = f"done {self.done}/{self.total}, running {running}, left {left - running}"
        if self.tty:
            self.bar.update(done_now)
            self.bar.set_postfix_str(text)
        else:
            meter = self.format_meter(self.done - self.skipped, self.total - self.skipped,
                                      time.perf_counter() - self.t0, unit="task")
            self.log(f"sweep: {text} | {meter}")

    def close(self):
        self.bar.close()


def run(tasks, out, address=None, workers=None, log=print):
    """Run every task not in OUT's cache, each once the tasks it comes after are done; store each
    as it finishes and copy its files into out. -> SweepRun. Raises SweepStopped on Ctrl-C."""
    names = [t.name for t in tasks]
    assert len(set(names)) == len(names), "task names must be unique"
    out = Path(out)
    cache = task_cache.TaskCache(out / TASK_FOLDER)
    cache.folder.mkdir(parents=True, exist_ok=True)
    cache.clean_partial()
    code, env = task_cache.code_sha256(), task_cache.numeric_env()
    expect = {t.name: {"code": code, "env": env, "inputs": {p: task_cache.file_sha256(p) for p in t.inputs}}
              for t in tasks}
    keys = {}
    for t in tasks:     # a task's key holds those of the tasks it comes after: their files are its inputs
        assert all(a in keys for a in t.after), f"{t.name} comes after a task that is not before it"
        keys[t.name] = task_cache.task_key((t.module, *t.argv, *(f"after {keys[a]}" for a in t.after)),
                                           expect[t.name]["inputs"], code, env)
    todo = [t for t in tasks if not cache.has(t.name, keys[t.name])]
    for t in tasks:
        if t not in todo:
            cache.materialise(t.name, keys[t.name], out)
    log(f"sweep: {len(tasks)} tasks, {len(tasks) - len(todo)} already done (skipped), {len(todo)} to run")
    timing = {"ray_start_s": 0.0, "tasks_s": 0.0}
    if todo:
        timing = _run_on_ray(todo, keys, expect, cache, out, address, workers, len(tasks), log)
    records = [dict(cache.record(t.name, keys[t.name]), task=t.name, key=keys[t.name]) for t in tasks]
    summary(records, {t.name for t in todo}, log)
    return SweepRun(records, timing)


def given_files(task, out):
    """The files under the task's `given` paths (relative to out), as bytes."""
    found = {}
    for rel in task.given:
        path = Path(out) / rel
        for f in [path] if path.is_file() else sorted(p for p in path.rglob("*") if p.is_file()):
            found[str(f.relative_to(out))] = f.read_bytes()
    return found


def _run_on_ray(todo, keys, expect, cache, out, address, workers, total, log):
    t0 = time.perf_counter()
    ray, temp = connect(address, workers)
    timing = {"ray_start_s": time.perf_counter() - t0}
    stopped = []
    previous = signal.signal(signal.SIGINT, lambda *_: stopped.append(True))   # checked between waits
    try:
        remote = ray.remote(num_cpus=1, max_calls=1, max_retries=RETRIES, retry_exceptions=False)(
            sweep_task.execute).options(runtime_env={"env_vars": dict(expect[todo[0].name]["env"])})
        slots = int(ray.cluster_resources().get("CPU", 1))
        log(f"sweep: Ray with {slots} CPUs on {len(ray.nodes())} node(s)"
            + (f" at {address}" if address else " (local)"))
        t0 = time.perf_counter()
        waiting, pending, done = list(todo), {}, {t.name for t in todo} ^ set(keys)
        progress = Progress(total, total - len(todo), slots, log)
        progress.update()
        while (waiting or pending) and not stopped:
            for t in [t for t in waiting if set(t.after) <= done]:     # in task order: the order is fixed
                waiting.remove(t)
                pending[remote.remote(t.module, list(t.argv), str(out), os.getcwd(), expect[t.name],
                                      given_files(t, out))] = t
            ready, _ = ray.wait(list(pending), num_returns=1, timeout=1.0)
            for ref in ready:
                t = pending.pop(ref)
                try:
                    record, files, text = ray.get(ref)
                except Exception as e:
                    for r in pending:
                        ray.cancel(r, force=True)
                    raise SystemExit(f"sweep: task {t.name} failed: {str(e).strip().splitlines()[-1]}")
                record.update(module=t.module, argv=list(t.argv))
                cache.store(t.name, keys[t.name], record, files, text)
                cache.materialise(t.name, keys[t.name], out)
                done.add(t.name)
                log(f"sweep: {t.name} done in {record['seconds']:.0f} s on {record['node']} ({record['node_id']})")
                progress.slots = int(ray.cluster_resources().get("CPU", 0))     # fewer after a node died
                progress.update(1)
        progress.close()
        timing["tasks_s"] = time.perf_counter() - t0
        if stopped:
            for r in pending:
                ray.cancel(r, force=True)
            log(f"sweep: stopped; {len(done)} of {total} tasks finished and kept in "
                f"{cache.folder}; run the same command again to resume")
            raise SweepStopped()
        return timing
    finally:
        signal.signal(signal.SIGINT, previous)
        ray.shutdown()
        if temp:
            import shutil
            shutil.rmtree(temp, ignore_errors=True)


def summary(records, ran, log):
    """What ran where: per node, its tasks and their seconds (tasks of this run only)."""
    by_node = {}
    for r in records:
        if r["task"] in ran:
            by_node.setdefault(f"{r['node']} ({r['node_id']})", []).append(r)
    for node, rs in sorted(by_node.items()):
        log(f"sweep: {node}: {len(rs)} tasks, {sum(r['seconds'] for r in rs):.0f} s: "
            + ", ".join(r["task"] for r in rs))
    log(f"sweep: {len(ran)} ran, {len(records) - len(ran)} skipped (already done)")


# --- the sweeps ----------------------------------------------------------------------------------
def evidence_tasks(quick, data, only=None):
    """grounding_lab.evidence's parts: each preset, each under each perturbation, the grid."""
    from .evidence import PERTURBATIONS, PRESET_RUNS
    size = ["--quick"] if quick else []
    tasks = [Task(p, "grounding_lab.evidence", ("--out", sweep_task.OUT, "--part", p, "--data", data, *size), (data,))
             for p in PRESET_RUNS + ("grid",)]
    tasks += [Task(f"{p}.{k}", "grounding_lab.evidence",
                   ("--out", sweep_task.OUT, "--part", p, "--perturb", k, "--data", data, *size), (data,))
              for p in PRESET_RUNS for k in PERTURBATIONS]
    return select(tasks, only)


GENERALISE_DATA = {"paper": "data/dataset_v1.json", "many_to_many": "data/dataset_many_to_many.json"}


def generalise_tasks(quick, fold_cap, m2m_cap, growth_sizes):
    """scripts/generalise.sh beyond the model families: per lexicon the full run with leave-one-out,
    then the other splits from that saved run; stage IV against the paper lexicon's full run;
    cost against lexicon size. fold_cap, m2m_cap: epoch caps (0 or None: the preset's)."""
    size = ["--quick"] if quick else []
    folds = ["--max-epochs", str(fold_cap)] if fold_cap and not quick else []
    full = {"paper": [], "many_to_many": ["--full-max-epochs", str(m2m_cap)] if m2m_cap and not quick else []}
    tasks = []
    for lex, data in GENERALISE_DATA.items():
        common = ("--data", data, "--out", f"{sweep_task.OUT}/{lex}", *size, *folds, *full[lex])
        tasks.append(Task(f"{lex}.loo", "grounding_lab.generalisation", (*common, "--splits", "loo"), (data,)))
        tasks.append(Task(f"{lex}.pairs", "grounding_lab.generalisation",
                          (*common, "--reuse", "--splits", "tool_pairs,basic_pairs"), (data,),
                          after=(f"{lex}.loo",), given=(f"{lex}/runs/full",)))
    tasks.append(Task("stage4", "grounding_lab.stage4", ("--data", GENERALISE_DATA["paper"], "--out",
                                                         f"{sweep_task.OUT}/stage4", *size, "--scratch",
                                                         f"{sweep_task.OUT}/paper/runs/full/checkpoint.pt"),
                      (GENERALISE_DATA["paper"],), after=("paper.loo",), given=("paper/runs/full",)))
    for name in other_families():          # stage IV of every other model family, trained from scratch too
        tasks.append(Task(f"stage4.{name}", "grounding_lab.stage4", ("--data", GENERALISE_DATA["paper"], "--out",
                                                                    f"{sweep_task.OUT}/stage4", "--model", name,
                                                                    *size), (GENERALISE_DATA["paper"],)))
    tasks.append(Task("growth", "grounding_lab.growth", ("--out", f"{sweep_task.OUT}/growth", "--sizes", growth_sizes,
                                                         *size), ("data/lexicon.json",)))
    return tasks


def other_families():
    from . import models
    return [n for n in models.FAMILIES if n != models.REFERENCE]


def train_tasks(groups, seeds, max_epochs, data):
    """A small sweep for tests and the overhead benchmark: seed groups of grounding_lab.train."""
    return [Task(f"seed_group_{g}", "grounding_lab.train",
                 ("--out", f"{sweep_task.OUT}/seed_group_{g}", "--data", data, "--seeds", str(seeds),
                  "--first-seed", str(g * seeds), "--max-epochs", str(max_epochs), "--quiet"), (data,))
            for g in range(groups)]


def select(tasks, only):
    if not only:
        return tasks
    names = only.split(",")
    unknown = sorted(set(names) - {t.name for t in tasks})
    if unknown:
        raise ValueError(f"no task named {', '.join(unknown)} (tasks: {', '.join(t.name for t in tasks)})")
    return [t for t in tasks if t.name in names]


def add_ray_options(p):
    p.add_argument("--address", help="join a running Ray cluster (ADDR, or auto); default: a local Ray")
    p.add_argument("--workers", type=positive, help="the local Ray's workers (default: one per core)")


def without_ray_options(argv):
    """A command line less --address and --workers, as a result records it: they decide no figure."""
    kept, skip = [], False
    for word in argv:
        if skip:
            skip = False
        elif word in ("--address", "--workers"):
            skip = True
        elif not word.startswith(("--address=", "--workers=")):
            kept.append(word)
    return kept


def positive(text):
    if not text.isdigit() or int(text) < 1:
        raise argparse.ArgumentTypeError(f"a whole number above 0, not {text!r}")
    return int(text)


def main(argv=None):
    p = argparse.ArgumentParser(description="Run a sweep's tasks on Ray (local, or a cluster with --address); "
                                "finished tasks are skipped on a second run.")
    p.add_argument("sweep", choices=("evidence", "generalise", "train"))
    p.add_argument("--out", required=True)
    p.add_argument("--data", default="data/dataset_v1.json")
    p.add_argument("--quick", action="store_true", help="evidence: the CI size")
    p.add_argument("--only", help="evidence, generalise: only these tasks (comma-separated names)")
    p.add_argument("--fold-epochs", type=int, default=600, help="generalise: the held-out folds' cap (0: the preset's)")
    p.add_argument("--m2m-full-epochs", type=int, default=1500,
                   help="generalise: the many-to-many full run's cap (0: the preset's)")
    p.add_argument("--growth-sizes", default="12,24,48", help="generalise: the lexicon sizes of the growth runs")
    p.add_argument("--seed-groups", type=positive, default=4, help="train: tasks")
    p.add_argument("--seeds", type=positive, default=2, help="train: seeds per task")
    p.add_argument("--max-epochs", type=positive, default=40, help="train: epochs per stage")
    add_ray_options(p)
    a = p.parse_args(argv)
    if not Path(a.data).is_file():
        p.exit(2, f"{p.prog}: data set {a.data} does not exist\n")
    try:
        tasks = (evidence_tasks(a.quick, a.data, a.only) if a.sweep == "evidence" else
                 select(generalise_tasks(a.quick, a.fold_epochs, a.m2m_full_epochs, a.growth_sizes), a.only)
                 if a.sweep == "generalise" else train_tasks(a.seed_groups, a.seeds, a.max_epochs, a.data))
    except ValueError as e:
        p.exit(2, f"{p.prog}: {e}\n")
    missing = sorted({f for t in tasks for f in t.inputs if not Path(f).is_file()})
    if missing:
        p.exit(2, f"{p.prog}: {', '.join(missing)} does not exist\n")
    try:
        run(tasks, a.out, a.address, a.workers)
    except SweepStopped:
        return 130
    return 0


if __name__ == "__main__":
    sys.exit(main())
