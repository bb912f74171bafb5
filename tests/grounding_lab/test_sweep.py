"""The sweep runner (grounding_lab.sweep) on a real two-node Ray cluster and on a local Ray.

One module-scoped cluster (local_cluster.py): a head and a second node, each `ray start --block` in
a process group of its own, with a private temp dir. On it a small training sweep (seed groups of
grounding_lab.train) runs while the second node is killed; its results must equal a one-worker local run's, and a
second run must skip every task. Ctrl-C must stop a sweep, say what is finished, and leave none of
its Ray processes behind. Every process is stopped by its own group id.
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
from grounding_lab.verify import compare

ROOT = Path(__file__).resolve().parents[2]
VENV_BIN = ROOT / ".venv" / "bin"
PY = str(VENV_BIN / "python")
GROUPS = 3
SWEEP = [PY, "-m", "grounding_lab.sweep", "train", "--seed-groups", str(GROUPS), "--seeds", "1", "--max-epochs", "5"]


def portable_env(**extra):
    from icub_sim.portable import portable_environ
    return dict(portable_environ(), **extra)


def metrics_of(out):
    return {p.parent.name: json.loads(p.read_text()) for p in sorted(Path(out).glob("seed_group_*/metrics.json"))}


@pytest.fixture(scope="module")
def setting(tmp_path_factory, data_path):
    """(the cluster, the one-worker run's folder): the run goes on while the cluster starts."""
    out = tmp_path_factory.mktemp("one_worker")
    reference = subprocess.Popen(SWEEP + ["--data", str(data_path), "--out", str(out), "--workers", "1"],
                                 stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True, env=portable_env(),
                                 cwd=ROOT, start_new_session=True)
    try:
        cluster = LocalCluster(nodes=2, cpus=1, env=portable_env())
    except BaseException:
        stop_group(reference)
        raise
    try:
        text, _ = reference.communicate(timeout=600)
        assert reference.returncode == 0, text[-3000:]
        yield cluster, out
    finally:
        assert cluster.stop(), "a Ray process of the test cluster outlived it"


def test_two_nodes_equal_one_worker_with_a_node_killed_mid_sweep(setting, tmp_path, data_path):
    cluster, one_worker = setting
    out = tmp_path / "two_nodes"
    command = SWEEP + ["--data", str(data_path), "--out", str(out), "--address", cluster.address]
    sweep = subprocess.Popen(command, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True, env=portable_env(),
                             cwd=ROOT, start_new_session=True)
    lines = []
    try:
        for line in sweep.stdout:
            lines.append(line)
            if " done in " in line:          # the first finished task: both nodes hold one more now
                assert cluster.kill_node(1)
                break
        lines += sweep.stdout.readlines()
        assert sweep.wait(timeout=600) == 0, "".join(lines)
    finally:
        if alive(sweep.pid):
            stop_group(sweep)
    text = "".join(lines)
    assert "on 2 node(s)" in text, text
    records = [json.loads(p.read_text()) for p in (out / "runs" / "tasks").glob("*/task.json")]
    assert len(records) == GROUPS
    ran_on = [r["node_id"] for r in records]
    # the second node died with a task of its own unfinished: that task (and what was left) ran on the head
    assert ran_on.count(cluster.node_ids[0]) >= GROUPS - 1 and set(ran_on) <= set(cluster.node_ids), ran_on
    got, want = metrics_of(out), metrics_of(one_worker)
    assert sorted(got) == [f"seed_group_{g}" for g in range(GROUPS)] and sorted(got) == sorted(want)
    for group in want:
        result = compare(want[group], got[group], exact=True)
        assert result["figures"] > 5 and not result["differ"] and not result["missing"], (group, result)


def test_a_second_run_skips_every_task(setting, data_path):
    cluster, one_worker = setting
    before = {p: p.stat().st_mtime_ns for p in (one_worker / "runs" / "tasks").rglob("task.json")}
    r = subprocess.run(SWEEP + ["--data", str(data_path), "--out", str(one_worker), "--address", cluster.address],
                       capture_output=True, text=True, env=portable_env(), cwd=ROOT, timeout=300)
    assert r.returncode == 0, r.stdout[-3000:] + r.stderr[-3000:]
    assert f"{GROUPS} tasks, {GROUPS} already done (skipped), 0 to run" in r.stdout, r.stdout
    assert f"0 ran, {GROUPS} skipped" in r.stdout, r.stdout
    assert {p: p.stat().st_mtime_ns for p in (one_worker / "runs" / "tasks").rglob("task.json")} == before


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
