"""The model interface (grounding_lab.models): every family's torch rollout equals its numpy step
(the live node's), jordan behind the interface is model.py's network, checkpoints carry the model
name and configuration and older ones still read, and no model reads the lexicon's `iterative`."""
import copy
from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest
import torch

from grounding_lab import checkpoint, compose, model, models, numpy_net
from grounding_lab.config import get_preset
from grounding_lab.data import Layout, load_dataset, normalisation_limits, stage_sequences
from grounding_lab.patterns import build_patterns

ROOT = Path(__file__).resolve().parents[2]

M2M = ROOT / "data" / "dataset_many_to_many.json"


@pytest.fixture(scope="module")
def m2m():
    if not M2M.is_file():
        pytest.skip("data/dataset_many_to_many.json is absent")
    d = load_dataset(M2M)
    cfg = replace(get_preset("default", data_path=str(M2M)), seeds=2, dtype="float64")
    lo, hi = normalisation_limits(d, cfg)
    return d, cfg, lo, hi


def init(name, d, cfg, lo, hi, seeds=(0, 1)):
    mc = models.model_config(name, config=cfg)
    return models.get(name).init(cfg, mc, Layout.of(d), list(seeds), torch.float64, dataset=d, lower=lo, upper=hi), mc


@pytest.mark.parametrize("name", sorted(models.FAMILIES))
def test_numpy_step_equals_torch_rollout(m2m, name):
    d, cfg, lo, hi = m2m
    p, mc = init(name, d, cfg, lo, hi)
    # perturb so that no unit sits at its initial symmetry
    g = torch.Generator().manual_seed(5)
    p = {k: v + (0 if k.startswith("_") else 0.3 * torch.randn(v.shape, generator=g, dtype=v.dtype))
         for k, v in p.items()}
    pats = build_patterns(d, stage_sequences(d, (2, 3)), cfg, lo, hi)
    y, _ = models.run(name, p, pats, True, mc)
    lay = pats.layout
    for k in (0, 1):
        pk = {a: b[k].numpy() for a, b in p.items()}
        for n in (0, 7, 13, 23):
            yn = models.numpy_rollout(name, pk, pats.static[n].numpy(), pats.joints[n, 0].numpy(), lay)
            assert np.abs(yn - y[:, k, n].numpy()).max() < 1e-12


def test_jordan_behind_the_interface_is_model_rollout(m2m):
    d, cfg, lo, hi = m2m
    p, mc = init("jordan", d, cfg, lo, hi)
    pats = build_patterns(d, stage_sequences(d, (2, 3)), cfg, lo, hi)
    for closed in (True, False):
        y, h = models.run("jordan", p, pats, closed, mc)
        y2, h2 = model.rollout(p["w_in"], p["w_out"], pats.static, pats.joints, closed, layout=pats.layout)
        assert torch.equal(y, y2) and torch.equal(h, h2)


@pytest.mark.parametrize("name", sorted(models.FAMILIES))
def test_iterative_is_never_an_input(m2m, name):
    """Flipping every action's `iterative` field leaves every model's input and output unchanged."""
    d, cfg, lo, hi = m2m
    flipped = copy.deepcopy(d)
    for s in flipped["sequences"]:
        s["iterative"] = not s["iterative"]
    for a in flipped["lexicon"]["actions"]:
        a["iterative"] = not a["iterative"]
    p, mc = init(name, d, cfg, lo, hi)
    pf, _ = init(name, flipped, cfg, lo, hi)
    a = build_patterns(d, stage_sequences(d, (2, 3)), cfg, lo, hi)
    b = build_patterns(flipped, stage_sequences(flipped, (2, 3)), cfg, lo, hi)
    assert torch.equal(a.static, b.static) and torch.equal(a.joints, b.joints) and torch.equal(a.targets, b.targets)
    assert torch.equal(models.run(name, p, a, True, mc)[0], models.run(name, pf, b, True, mc)[0])


@pytest.mark.parametrize("name", ["transfer", "mtrnn"])
def test_training_lowers_the_error_and_checkpoint_carries_the_model(m2m, name, tmp_path):
    d, cfg, lo, hi = m2m
    cfg = replace(cfg, max_epochs=40, dtype="float32")
    mc = models.model_config(name, config=cfg)
    by_stage, stages, _ = compose.full_run(name, d, cfg, mc, lo, hi, 40, tmp_path)
    assert all(np.all(r.mse_end < r.mse_start) for r in stages)
    blob = checkpoint.read(tmp_path / "checkpoint.pt", d["lexicon"])
    assert checkpoint.model_of(blob) == (name, mc)
    got = checkpoint.stage_params(blob, 3)
    assert set(got) == set(by_stage[3])
    with pytest.raises(checkpoint.CheckpointError, match="not a Jordan net"):
        checkpoint.load(tmp_path / "checkpoint.pt")
    net = numpy_net.load(tmp_path / "best.pt", lexicon_sha256=d["lexicon_sha256"])
    assert isinstance(net, numpy_net.ExportedModel) and net.model == name
    pats = build_patterns(d, stage_sequences(d, (3,)), replace(cfg, dtype="float64"), lo, hi)
    k = blob["seeds"].index(net.seed)
    y, _ = models.run(name, models.to(models.select(got, slice(k, k + 1)), torch.float64), pats, True, mc)
    lay = pats.layout
    for n in (0, 5):       # the live loop: the export stepped with its state units fed back
        x = pats.static[n, :lay.n_in].numpy().copy()
        joints, state = pats.joints[n, 0].numpy(), np.full(lay.n_joint, 0.5)
        for t in range(12):
            x[lay.in_joints], x[lay.in_state] = joints, state
            out, _ = net.step(x)
            assert np.abs(out - y[t, 0, n].numpy()).max() < 1e-9
            state = joints = out[lay.out_joints]


def test_older_checkpoints_read_as_jordan():
    blob = checkpoint.read(ROOT / "models" / "default.pt")
    assert checkpoint.model_of(blob) == ("jordan", {"hidden": blob["config"]["hidden"]})
    assert set(checkpoint.stage_params(blob, 3)) == {"w_in", "w_out"}


def test_size_matched_jordan(m2m):
    d, cfg, lo, hi = m2m
    lay = Layout.of(d)
    spec = compose.model_list("jordan,mtrnn,jordan_matched", lay, d, cfg)
    sizes = {}
    for name, mc in spec:
        p, _ = init(name, d, replace(cfg, hidden=mc.get("hidden", cfg.hidden)), lo, hi, seeds=(0,))
        if name == "jordan":
            p = models.get("jordan").init(cfg, mc, lay, [0], torch.float64)
        sizes[compose.label(name, mc)] = models.n_params(p)
    matched = [k for k in sizes if k.startswith("jordan_h")]
    assert len(matched) == 1
    step = lay.n_in + 1 + lay.n_out          # one more hidden unit
    assert abs(sizes[matched[0]] - sizes["mtrnn"]) <= step / 2


@pytest.mark.parametrize("n", [12, 24, 48])
def test_grown_lexicons_reuse_the_recorded_actions(m2m, n):
    from grounding_lab.grown import check, grown
    d = m2m[0]
    g = grown(d, n)
    check(g)
    assert len(g["lexicon"]["tools"]) == n and len(g["lexicon"]["actions"]) == len(d["lexicon"]["actions"])
    recorded = {tuple(map(tuple, s["joints_rad"])) for s in d["sequences"]}
    assert all(tuple(map(tuple, s["joints_rad"])) in recorded for s in g["sequences"])
    assert sum(s["stage"] == 3 for s in g["sequences"]) == 2 * n


def test_hold_out_removes_only_that_command(m2m):
    from grounding_lab.train import held_out_dataset
    d = m2m[0]
    h = held_out_dataset(d, ["use  knife"])
    gone = [s for s in d["sequences"] if s not in h["sequences"]]
    assert [(s["stage"], s["action_word"], s["object_word"]) for s in gone] == [(3, "USE", "KNIFE")]
    with pytest.raises(ValueError, match="no command"):
        held_out_dataset(d, ["USE SPOON"])


def test_grounding_train_model_option(m2m, tmp_path):
    from grounding_lab import train
    train.main(["--model", "jordan", "--model-config", '{"hidden": 5}', "--seeds", "1", "--max-epochs", "3",
                "--data", str(M2M), "--out", str(tmp_path / "j5"), "--quiet"])
    blob = checkpoint.read(tmp_path / "j5" / "checkpoint.pt")
    assert checkpoint.model_of(blob) == ("jordan", {"hidden": 5})
    assert blob["stages"][2]["w_in"].shape[-1] == 5
    train.main(["--model", "transfer", "--seeds", "1", "--max-epochs", "3", "--data", str(M2M), "--out",
                str(tmp_path / "t"), "--quiet", "--hold-out", "MAKE SAW"])
    blob = checkpoint.read(tmp_path / "t" / "checkpoint.pt")
    assert checkpoint.model_of(blob)[0] == "transfer" and blob["extra"] == {"held_out": ["MAKE SAW"]}
    with pytest.raises(SystemExit) as e:
        train.main(["--model", "nope", "--out", str(tmp_path / "x")])
    assert e.value.code == 2


def test_a_family_setting_in_the_model_list_names_its_run(m2m):
    d, cfg, _, _ = m2m
    spec = compose.model_list("jordan,transfer,transfer:hidden=40,mtrnn:slow=4;tau_slow=8", Layout.of(d), d, cfg)
    assert [compose.label(n, mc) for n, mc in spec] == ["jordan", "transfer", "transfer_h40", "mtrnn_slow4_tau_slow8"]
    assert spec[2][1]["hidden"] == 40 and spec[3][1]["tau_slow"] == 8
    for bad, says in (("transfer:hidden", "KEY=VALUE"), ("transfer:hidden=big", "not a number"),
                      ("transfer:depth=2", "no setting")):
        with pytest.raises(ValueError, match=says):
            compose.model_list(bad, Layout.of(d), d, cfg)


SOURCES = Path(__file__).resolve().parents[2] / "ros_ws" / "src"
FAMILY_MODULES = {SOURCES / "grounding_lab" / "grounding_lab" / "models" / f"{n}.py" for n in models.FAMILIES}


def test_no_code_outside_a_family_asks_which_family_it_is():
    """Shared code (evaluation, nulls, splits, reports, checkpoints, the live node, the viewer) asks a
    family's module (models.trait, its functions) instead of comparing its name with a literal."""
    names = "|".join(models.FAMILIES)
    asks = __import__("re").compile(rf"""(==|!=)\s*["']({names})["']|["']({names})["']\s*(==|!=)""")
    found = [f"{p.relative_to(SOURCES)}:{i}: {line.strip()}" for p in sorted(SOURCES.rglob("*.py"))
             if p not in FAMILY_MODULES for i, line in enumerate(p.read_text().splitlines(), 1) if asks.search(line)]
    assert not found, "\n".join(found)


def test_traits_default_where_a_family_is_silent():
    assert models.trait("jordan", "PAPER_FORMAT") and not models.trait("mtrnn", "PAPER_FORMAT")
    assert models.trait("transfer", "CARRIED_TO_BASIC") and not models.trait("jordan", "CARRIED_TO_BASIC")
    assert models.model_config("jordan", config=get_preset("default", hidden=21))["hidden"] == 21
    assert models.model_config("transfer", config=get_preset("default", hidden=21))["hidden"] == 13


PAPER = ROOT / "data" / "dataset_v1.json"


@pytest.mark.parametrize("name", sorted(models.FAMILIES))
def test_stage_iv_teaches_words_added_later_to_every_model(name):
    """Stage IV through the interface: a base trained without the new actions learns them (its
    error on the new words' sequences falls), and stage4 scores every condition for the family."""
    from grounding_lab import stage4
    if not PAPER.is_file():
        pytest.skip("data/dataset_v1.json is absent")
    d = load_dataset(PAPER)
    cfg = replace(get_preset("default", data_path=str(PAPER)), seeds=2, max_epochs=60)
    lo, hi = normalisation_limits(d, cfg)
    mc = models.model_config(name, config=cfg)
    new = stage4.new_actions(d)
    base = models.get(name).train_stages(stage4.split_dataset(d, new), cfg, mc, lo, hi)
    taught = build_patterns(d, [s for s in stage_sequences(d, (1, 2, 3)) if s["action"] in new], cfg, lo, hi)
    r = models.train_stage4(name, base[-1].params, d, [taught], np.zeros(2, int), cfg, mc, lo, hi)
    assert np.all(r.mse_end < r.mse_start)
    if "_moves" in base[-1].params:       # a family that keeps the recorded movements gets the new ones
        rows = [i for i, a in enumerate(d["lexicon"]["actions"]) if a["name"] in new]
        assert float(base[-1].params["_moves"][:, rows].abs().max()) == 0.0
        recorded = models.get(name).movements(d, lo, hi, r.params["_moves"].dtype)[rows]
        assert float(recorded.abs().sum()) > 0.0 and torch.equal(r.params["_moves"][0, rows], recorded)
    got = stage4.run_all(PAPER, None, seeds=2, max_epochs=30, model=name, log=lambda m: None)
    assert got["model"] == name and got["label"] == name
    assert {len(v) for v in got["per_seed"].values()} == {2}
    assert stage4.out_name(got["label"]) == ("stage4.json" if name == models.REFERENCE else f"stage4_{name}.json")


def test_the_generalise_sweep_runs_stage_iv_for_every_family():
    from grounding_lab import sweep
    names = [t.name for t in sweep.generalise_tasks(True, 0, 0, "12")]
    assert "stage4" in names and all(f"stage4.{n}" in names for n in models.FAMILIES if n != models.REFERENCE)
