"""Training speed, every engine on the same batch in one run; prints one JSON line.

    python -m grounding_lab.bench [--epochs 2000] [--baseline-epochs 60] [--worst-case]

Parts (each figure with its baselines from the same run, since the machine is shared):
  gradient   ms per gradient of one 25-seed stage-III batch: the hand-written BPTT (bptt.py),
             autograd on model.rollout, torch.func.grad, torch.compile (with its compile time)
             and one fused epoch (fused.cpp: forward, gradient and update);
  training   seed-epochs/s for 25 seeds x 3 stages, no early stopping: fused, torch BPTT and a
             plain autograd trainer (model.rollout + loss.backward + torch.optim);
  headline   the issue's figure: fused and plain autograd, 25 seeds, one process with as many
             threads as this process has cores, and their ratio;
  batches    fused and torch seed-epochs/s at 25, 100 and 300 networks per batch;
  worst case the 25 x 3 x 10,000-epoch run at the headline's threads, measured with
             --worst-case, else extrapolated.
Rates are wall-clock; *_cpu figures divide by this process's CPU time instead, which a
loaded machine inflates less.
"""
import argparse
import json
import os
import statistics
import time
from dataclasses import replace

import torch

from . import bptt, fused, model
from .config import get_preset
from .data import STEPS, Layout, load_dataset, normalisation_limits, stage_sequences
from .patterns import build_patterns
from .seed import init_weights
from .trainer import keep_freed_memory, train_all_stages


def timed(fn):
    wall, cpu = time.perf_counter(), time.process_time()
    out = fn()
    return out, time.perf_counter() - wall, time.process_time() - cpu


def rates(seed_epochs, wall, cpu):
    return {"seed_epochs": seed_epochs, "seconds": round(wall, 3), "seed_epochs_per_s": round(seed_epochs / wall, 1),
            "seed_epochs_per_s_cpu": round(seed_epochs / cpu, 1)}


def masked_loss(w_in, w_out, pats, config):
    """E summed over seeds (each seed's E depends on its own weights only), as bptt.errors."""
    y, _ = model.rollout(w_in, w_out, pats.static, pats.joints, config.closed_loop_training,
                         classic=config.classic_jordan)
    N = pats.static.shape[0]
    target = bptt.targets_over_time(pats).view(STEPS, 1, N, -1)
    weight = torch.ones(target.shape[-1], dtype=w_in.dtype)
    weight[pats_motor(pats)] = config.motor_loss_weight
    return 0.5 * ((y - target) ** 2 * pats.mask * weight).sum() / N


def pats_motor(pats):
    layout = getattr(pats, "layout", None)
    if layout is not None:
        return layout.out_joints
    from .data import OUT_JOINTS  # the fixed layout, before data.Layout
    return OUT_JOINTS


def autograd_train(dataset, config, lower, upper, epochs):
    """The plain baseline: every stage, model.rollout + autograd + torch.optim, no stopping."""
    from .reference import optimiser
    w_in, w_out = init_weights(list(range(config.seeds)), config.hidden, config.init_range,
                               getattr(torch, config.dtype), *weight_sizes(dataset))
    for stages in config.stage_sets:
        pats = build_patterns(dataset, stage_sequences(dataset, stages), config, lower, upper)
        w_in, w_out = w_in.clone().requires_grad_(), w_out.clone().requires_grad_()
        opt = optimiser([w_in, w_out], config)
        for _ in range(epochs):
            opt.zero_grad()
            masked_loss(w_in, w_out, pats, config).backward()
            opt.step()
        w_in, w_out = w_in.detach(), w_out.detach()
    return w_in, w_out


def weight_sizes(dataset):
    layout = Layout.of(dataset)
    return layout.n_in, layout.n_out


def per_call_ms(fn, reps):
    fn()
    times = []
    for _ in range(reps):
        t = time.perf_counter()
        fn()
        times.append(time.perf_counter() - t)
    return round(1000 * statistics.median(times), 3)


def gradient_part(dataset, config, lower, upper, reps, compile_too):
    pats = build_patterns(dataset, stage_sequences(dataset, config.stage_sets[2]), config, lower, upper)
    w_in, w_out = init_weights(range(25), config.hidden, config.init_range, torch.float32, *weight_sizes(dataset))
    targets, mask = bptt.targets_over_time(pats), bptt.mask_over_time(pats)

    def hand():
        r = bptt.forward(w_in, w_out, pats.static, pats.joints, config.closed_loop_training)
        diff = bptt.output_error(r, targets, mask)
        bptt.errors(diff, mask)
        diff[..., pats_motor(pats)] *= config.motor_loss_weight
        return bptt.backward(w_in, w_out, pats.static, r, diff)

    def autograd():
        a, b = w_in.clone().requires_grad_(), w_out.clone().requires_grad_()
        return torch.autograd.grad(masked_loss(a, b, pats, config), (a, b))

    func_grad = torch.func.grad(lambda a, b: masked_loss(a, b, pats, config), argnums=(0, 1))
    out = {"batch": "25 seeds, stage III, default preset, float32",
           "hand_bptt_ms": per_call_ms(hand, reps), "autograd_ms": per_call_ms(autograd, reps),
           "torch_func_ms": per_call_ms(lambda: func_grad(w_in, w_out), reps)}
    # All three give the same gradient (the benchmark would be meaningless otherwise).
    g_hand, g_auto = hand(), autograd()
    out["max_abs_gradient_difference"] = float(max((x - y).abs().max() for x, y in zip(g_hand, g_auto)))
    if compile_too:
        try:
            compiled = torch.compile(lambda a, b: masked_loss(a, b, pats, config))

            def compiled_grad():
                a, b = w_in.clone().requires_grad_(), w_out.clone().requires_grad_()
                compiled(a, b).backward()
                return a.grad, b.grad
            _, compile_s, _ = timed(compiled_grad)
            out["torch_compile_ms"] = per_call_ms(compiled_grad, reps)
            out["torch_compile_first_call_s"] = round(compile_s, 1)
        except Exception as err:   # inductor needs a working C++ toolchain; say why it did not run
            out["torch_compile_error"] = f"{type(err).__name__}: {str(err)[:200]}"
    if fused.available():
        batch = fused.Batch(w_in.numpy(), w_out.numpy(), pats.static.numpy(), pats.joints.numpy(),
                            pats.targets.numpy(), pats.mask.numpy(), [0] * 25, [pats.static.shape[0]] * 25, config,
                            config.learning_rate, config.momentum, -1.0, -1.0, 10 ** 9, 10 ** 9,
                            **({"layout": pats.layout} if getattr(pats, "layout", None) is not None else {}))
        out["fused_epoch_ms"] = per_call_ms(lambda: batch.run(1), reps)
    out["autograd_over_hand"] = round(out["autograd_ms"] / out["hand_bptt_ms"], 2)
    return out


def training(dataset, config, lower, upper, epochs, engine, seeds=None):
    c = config if seeds is None else replace(config, seeds=seeds)
    _, wall, cpu = timed(lambda: train_all_stages(dataset, c, lower, upper, max_epochs=epochs, engine=engine))
    return rates(c.seeds * len(c.stage_sets) * epochs, wall, cpu)


def builds_part(dataset, config, lower, upper, epochs):
    """Seed-epochs/s of each fused build in the same run: what the portable default costs."""
    out, before = {}, os.environ.get(fused.BUILD_VARIABLE)
    try:
        for name in fused.BUILD_FLAGS:
            if not fused.available(name=name):
                out[name] = {"error": f"the {name} build does not compile here"}
                continue
            os.environ[fused.BUILD_VARIABLE] = name
            out[name] = training(dataset, config, lower, upper, epochs, "fused")
    finally:
        if before is None:
            os.environ.pop(fused.BUILD_VARIABLE, None)
        else:
            os.environ[fused.BUILD_VARIABLE] = before
    if all("seed_epochs_per_s" in out[n] for n in fused.BUILD_FLAGS):
        rate = lambda name: out[name]["seed_epochs_per_s"]
        out["native_over_portable"] = round(rate("native") / rate("portable"), 2)
    out["default"] = fused.build_name()
    return out


def headline(dataset, config, lower, upper, a):
    """The issue's figure: 25 seeds in one process using every core, fused against plain
    autograd with as many torch threads (so the ratio compares like with like)."""
    if not fused.available():
        return {"threads": config.num_threads, "error": "the fused trainer is not built (scripts/setup.sh)"}
    before = torch.get_num_threads()
    torch.set_num_threads(config.num_threads)
    try:
        _, wall, cpu = timed(lambda: autograd_train(dataset, config, lower, upper, a.baseline_epochs))
        autograd = rates(25 * 3 * a.baseline_epochs, wall, cpu)
        fast = training(dataset, config, lower, upper, a.epochs, "fused")
    finally:
        torch.set_num_threads(before)
    return {"threads": config.num_threads, "seed_epochs_per_s": fast["seed_epochs_per_s"],
            "seconds": fast["seconds"], "autograd_seed_epochs_per_s": autograd["seed_epochs_per_s"],
            "fused_over_autograd": round(fast["seed_epochs_per_s"] / autograd["seed_epochs_per_s"], 2)}


def main(argv=None):
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--data", default="data/dataset_v1.json")
    p.add_argument("--preset", default="default")
    p.add_argument("--epochs", type=int, default=2000, help="fused epochs per stage (default 2000)")
    p.add_argument("--baseline-epochs", type=int, default=60, help="torch and autograd epochs per stage")
    p.add_argument("--batch-epochs", type=int, default=200, help="fused epochs per stage in the batch-size part")
    p.add_argument("--reps", type=int, default=30, help="gradient calls timed per method")
    p.add_argument("--no-compile", action="store_true", help="skip torch.compile (its first call compiles)")
    p.add_argument("--worst-case", action="store_true", help="also run the full 25 x 3 x 10,000 fused run")
    p.add_argument("--threads", type=int, default=None)
    a = p.parse_args(argv)
    config = get_preset(a.preset, data_path=a.data, seeds=25, num_threads=a.threads)
    config = replace(config, mse_threshold=-1.0, motor_mse_threshold=None)   # never stop early
    keep_freed_memory()
    torch.set_num_threads(config.num_threads)
    torch.set_flush_denormal(True)
    dataset = load_dataset(config.data_path)
    lower, upper = normalisation_limits(dataset, config)
    say = lambda msg: print(f"bench: {msg}", flush=True, file=__import__("sys").stderr)
    out = {"preset": a.preset, "threads": config.num_threads, "dtype": config.dtype,
           "fused_available": fused.available()}
    say("gradient: hand-written BPTT, autograd, torch.func, torch.compile, fused")
    out["gradient"] = gradient_part(dataset, config, lower, upper, a.reps, not a.no_compile)
    say("training: 25 seeds x 3 stages with each engine")
    t = {}
    _, wall, cpu = timed(lambda: autograd_train(dataset, config, lower, upper, a.baseline_epochs))
    t["autograd"] = rates(25 * 3 * a.baseline_epochs, wall, cpu)
    t["torch_bptt"] = training(dataset, config, lower, upper, a.baseline_epochs, "torch")
    if fused.available():
        t["fused"] = training(dataset, config, lower, upper, a.epochs, "fused")
        t["fused_over_autograd"] = round(t["fused"]["seed_epochs_per_s"] / t["autograd"]["seed_epochs_per_s"], 2)
        t["fused_over_autograd_cpu"] = round(t["fused"]["seed_epochs_per_s_cpu"]
                                             / t["autograd"]["seed_epochs_per_s_cpu"], 2)
        t["fused_over_torch_bptt"] = round(t["fused"]["seed_epochs_per_s"] / t["torch_bptt"]["seed_epochs_per_s"], 2)
    out["training"] = t
    say("builds: the portable (default) and native fused builds, 25 seeds x 3 stages each")
    out["builds"] = builds_part(dataset, config, lower, upper, a.epochs)
    cores = len(os.sched_getaffinity(0))
    say(f"headline: fused and autograd, one process, {cores} threads")
    out["headline"] = headline(dataset, replace(config, num_threads=cores), lower, upper, a)
    if "seed_epochs_per_s" in out["headline"]:
        # torch's threads slow its tiny ops down: the ratio is also given against autograd at its best
        best_autograd = max(out["headline"]["autograd_seed_epochs_per_s"], t["autograd"]["seed_epochs_per_s"])
        out["headline"]["fused_over_best_autograd"] = round(out["headline"]["seed_epochs_per_s"] / best_autograd, 2)
    say("batches: 25, 100, 300 networks")
    out["batches"] = {}
    for k in (25, 100, 300):
        row = {"torch_bptt": training(dataset, config, lower, upper, max(a.baseline_epochs // 3, 5), "torch", k)
               ["seed_epochs_per_s"]}
        if fused.available():
            row["fused"] = training(dataset, config, lower, upper, a.batch_epochs, "fused", k)["seed_epochs_per_s"]
        out["batches"][str(k)] = row
    best = out["headline"] if fused.available() else t["torch_bptt"]
    out["worst_case_threads"] = best.get("threads", config.num_threads)
    out["worst_case_full_run_s_extrapolated"] = round(75 * 10_000 / best["seed_epochs_per_s"], 1)
    if a.worst_case and fused.available():
        say(f"worst case: 25 x 3 x 10,000 fused, {out['worst_case_threads']} threads")
        c = replace(config, num_threads=out["worst_case_threads"])
        out["worst_case_full_run_s"] = training(dataset, c, lower, upper, 10_000, "fused")["seconds"]
    print(json.dumps(out))


if __name__ == "__main__":
    main()
