"""The sweep runner (grounding_lab.sweep) on a real two-node Ray cluster and on a local Ray.

One module-scoped cluster (local_cluster.py): a head and a second node of one CPU each, each `ray
start --block` in a process group of its own, with a private temp dir. On it the quick evidence
sweep (`reproduce.sh --quick --verify`, the ten parts of grounding_lab.evidence) runs while the
second node is killed; every figure must equal the committed results/quick to the number, as the
one-worker local run's do (grounding_lab.bench_sweep), and a second run must skip every task.
Ctrl-C must stop a sweep, say what is finished, and leave none of its Ray processes behind.
Every process is stopped by its own group id.
"""
import json
import os
import re
import shutil
import signal
import subprocess
import tempfile
import time
from pathlib import Path

import pytest

from grounding_lab import task_cache
from grounding_lab.local_cluster import LocalCluster, alive, processes_mentioning, stop_group

ROOT = Path(__file__).resolve().parents[2]
VENV_BIN = ROOT / ".venv" / "bin"
PY = str(VENV_BIN / "python")
GROUPS = 3
SWEEP = [PY, "-m", "grounding_lab.sweep", "train", "--seed-groups", str(GROUPS), "--seeds", "1", "--max-epochs", "5"]
REPRODUCE = ["bash", str(ROOT / "scripts" / "reproduce.sh"), "--quick"]
PARTS = 10      # grounding_lab.evidence's parts: 3 presets, each perturbed twice, and the grid


def portable_env(**extra):
    from icub_sim.portable import portable_environ
    return dict(portable_environ(), **extra)


@pytest.fixture(scope="module")
def cluster():
    cluster = LocalCluster(nodes=2, cpus=1, env=portable_env())
    try:
        yield cluster
    finally:
        assert cluster.stop(), "a Ray process of the test cluster outlived it"


@pytest.fixture(scope="module")
def two_node_run(cluster, tmp_path_factory):
    """(the verify run's output, its folder): the quick sweep on both nodes, the second killed
    when the first part has finished (both nodes hold a part then)."""
    tmp = tmp_path_factory.mktemp("two_nodes")
    sweep = subprocess.Popen(REPRODUCE + ["--verify", "--address", cluster.address], stdout=subprocess.PIPE,
                             stderr=subprocess.STDOUT, text=True, env=dict(os.environ, TMPDIR=str(tmp)),
                             cwd=ROOT, start_new_session=True)
    lines = []
    try:
        for line in sweep.stdout:
            lines.append(line)
            if " done in " in line:
                assert cluster.kill_node(1)
                break
        lines += sweep.stdout.readlines()
        assert sweep.wait(timeout=900) == 0, "".join(lines)[-4000:]
    finally:
        if alive(sweep.pid):
            stop_group(sweep)
    (folder,) = [p for p in tmp.iterdir() if p.name.startswith("reproduce-verify.")]
    return "".join(lines), folder


def test_the_quick_sweep_on_two_nodes_with_one_killed_reproduces_results_quick(cluster, two_node_run):
    text, folder = two_node_run
    last = text.strip().splitlines()[-1]
    assert "on 2 node(s)" in text, text
    assert last.startswith("verify: ") and last.endswith(": REPRODUCED") and "equal to the number" in last, text
    records = [json.loads(p.read_text()) for p in (folder / "runs" / "tasks").glob("*/task.json")]
    assert len(records) == PARTS
    ran_on = [r["node_id"] for r in records]
    # the second node died with a part of its own unfinished: that part (and what was left) ran on the head
    assert ran_on.count(cluster.node_ids[0]) >= PARTS - 1 and set(ran_on) <= set(cluster.node_ids), ran_on


def test_the_quick_sweep_writes_the_report_figures_and_evidence(two_node_run):
    _, folder = two_node_run
    m = json.loads((folder / "metrics.json").read_text())
    assert set(m) == {"default", "paper"} and m["default"]["seeds"] == 3
    report = (folder / "report.md").read_text()
    assert report.startswith("# Results") and report.index("## Claims") < report.index("## Ablations")
    assert (folder / "default" / "fig7_dtw_after_III.png").is_file()
    ev = json.loads((folder / "evidence.json").read_text())
    assert set(ev["presets"]) == {"default_paired", "default_split", "paper"}
    for name in ("default_" + ev["default_stage_one"], "paper"):
        pe = ev["presets"][name]
        assert set(pe["per_seed"]) == {"trained", "untrained", "stage_I_only", "shuffled_labels"}
        for row in pe["claims"]:
            # 3 seeds: the smallest two-sided Wilcoxon p is 0.25, so nothing can be shown
            assert row["verdict"] == "not shown"
            assert set(row["tests"]) == {"untrained", "stage_I_only", "shuffled_labels"}
            assert set(row["perturbed"]) == {"native", "jitter"} and row["fragile"] is False
            assert f"| {row['claim']} |" in report
    assert len(ev["sensitivity"]["points"]) == 2
    assert ev["provenance"]["canonical_data"] is True and ev["provenance"]["build"] == "portable"
    assert ev["provenance"]["data_sha256"] in report


def test_a_second_run_skips_every_task(cluster, two_node_run):
    _, folder = two_node_run
    before = {p: p.stat().st_mtime_ns for p in (folder / "runs" / "tasks").rglob("task.json")}
    r = subprocess.run(REPRODUCE + ["--out", str(folder), "--address", cluster.address],
                       capture_output=True, text=True, cwd=ROOT, timeout=300)
    assert r.returncode == 0, r.stdout[-3000:] + r.stderr[-3000:]
    assert f"{PARTS} tasks, {PARTS} already done (skipped), 0 to run" in r.stdout, r.stdout
    assert f"0 ran, {PARTS} skipped" in r.stdout, r.stdout
    assert {p: p.stat().st_mtime_ns for p in (folder / "runs" / "tasks").rglob("task.json")} == before


def test_ctrl_c_stops_the_sweep_and_leaves_no_ray_process(tmp_path, data_path):
    private_tmp = Path(tempfile.mkdtemp(prefix="gsi-", dir="/tmp"))     # short: Ray's socket paths
    command = SWEEP + ["--data", str(data_path), "--out", str(tmp_path / "out"), "--workers", "1"]
    # TMPDIR: the local Ray's folder lands here, so a process left behind would name it
    sweep = subprocess.Popen(command, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True, cwd=ROOT,
                             env=portable_env(TMPDIR=str(private_tmp)), start_new_session=True)
    lines = []
    try:
        for line in sweep.stdout:
            lines.append(line)
            if "sweep: Ray with" in line:    # the tasks are submitted
                time.sleep(2)
                os.killpg(sweep.pid, signal.SIGINT)     # what a terminal's Ctrl-C sends: the whole group
                break
        lines += sweep.stdout.readlines()
        status = sweep.wait(timeout=120)
    finally:
        if alive(sweep.pid):
            stop_group(sweep)
        shutil.rmtree(private_tmp, ignore_errors=True)      # the check below looks for its name only
    text = "".join(lines)
    assert status == 130 and "Traceback" not in text, text
    stopped = re.search(rf"sweep: stopped; ([0-{GROUPS - 1}]) of {GROUPS} tasks finished", text)
    assert stopped and "run the same command again to resume" in text, text
    for _ in range(50):                  # the last of Ray's processes exit just after the driver
        if not alive(sweep.pid) and not processes_mentioning(str(private_tmp)):
            break
        time.sleep(0.2)
    assert not alive(sweep.pid) and not processes_mentioning(str(private_tmp))
    entries = list((tmp_path / "out" / "runs" / "tasks").iterdir())
    assert len(entries) == int(stopped[1]) and all((e / "task.json").is_file() for e in entries), entries



def test_a_task_key_changes_with_what_decides_its_result():
    base = dict(argv=["m", "--seeds", "3"], inputs={"d.json": "a" * 64}, code="c" * 64, env={"ICUB_PORTABLE": "1"})
    key = task_cache.task_key(**base)
    assert key == task_cache.task_key(**base)
    for change in (dict(argv=["m", "--seeds", "4"]), dict(inputs={"d.json": "b" * 64}), dict(code="d" * 64),
                   dict(env={"ICUB_PORTABLE": "1", "GROUNDING_LAB_BUILD": "native"})):
        assert task_cache.task_key(**dict(base, **change)) != key, change


def test_a_cache_entry_is_whole_or_absent(tmp_path):
    cache = task_cache.TaskCache(tmp_path / "tasks")
    cache.folder.mkdir()
    (cache.folder / ".tmp-part-0123-99").mkdir()      # what a kill during store leaves
    cache.clean_partial()
    assert not list(cache.folder.iterdir())
    cache.store("part", "0123", {"seconds": 1.0}, {"runs/a/metrics.json": b"{}"}, "log")
    assert cache.has("part", "0123") and not cache.has("part", "4567")
    cache.materialise("part", "0123", tmp_path / "out")
    assert (tmp_path / "out" / "runs" / "a" / "metrics.json").read_bytes() == b"{}"
    assert not list((tmp_path / "out").rglob("*.tmp"))
