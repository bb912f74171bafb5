"""The model sweep at CI size, through the scripts a user runs: every family on the many-to-many
lexicon, leave-one-out (generalise.sh --quick --models-only), then the lexicon grown to 12 tools
(grown_models.sh --quick), and the report with its figure first."""
import json
import subprocess

from icub_sim.lexicon import repo_root

ROOT = repo_root()


def run(args, timeout=1500):
    r = subprocess.run(["bash", *args], cwd=ROOT, capture_output=True, text=True, timeout=timeout)
    assert r.returncode == 0, (r.stdout[-2000:], r.stderr[-3000:])
    return r.stdout


def test_every_model_runs_held_out_and_the_report_opens_with_the_figure(tmp_path):
    out = tmp_path / "generalisation"
    log = run(["scripts/generalise.sh", "--quick", "--models-only", "--out", str(out)])
    assert "sweep: done 5/5" in log
    m2m = out / "models" / "many_to_many"
    labels = sorted(p.stem for p in m2m.glob("*.json"))
    assert labels[0] == "jordan" and labels[1].startswith("jordan_h"), labels
    assert labels[2:] == ["mtrnn", "transfer", "transfer_h40"], labels
    for lab in labels:
        r = json.loads((m2m / f"{lab}.json").read_text())
        loo = r["splits"]["loo"]
        assert r["n_params"] > 0 and loo["applicable"] and loo["folds_n"] == 12
        assert len(loo["per_seed"]["held_out"]["command"]) == 3
        nulls = {"held_out_vs_stage_II_only", "held_out_vs_untrained", "held_out_vs_shuffled_labels"}
        assert set(loo["tests"]) >= nulls
    run(["scripts/grown_models.sh", "--quick", "--out", str(out)])
    grown = json.loads((out / "models" / "many_to_many_12" / "transfer_h40.json").read_text())
    assert grown["tools_per_abstract_word"] == 12 and grown["model_config"]["hidden"] == 40
    report = (out / "report.md").read_text()
    assert report.index("![held-out accuracy against tools per abstract word](models.png)") < report.index("### Goals")
    assert "transfer_h40" in report and "| many-to-many, 48 tools, two-tool split |" in report
    assert (out / "models.png").stat().st_size > 20_000
