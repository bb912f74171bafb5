"""The portable build of the fused trainer gives the same bits on every x86-64 CPU.

Its weights after a short training equal a committed fixture to the last bit, and the compile
target does not move them: x86-64-v2 (SSE4.2) and x86-64-v3 (AVX2, FMA) give the same bits as
the generic x86-64 build. The native build (-march=native -ffast-math) is only held to the
portable one within a tolerance. Regenerate the fixture (only after a deliberate change of
the arithmetic) with:

    .venv/bin/python tests/grounding_lab/test_portable_build.py --write
"""
import platform
import sys
from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest
import torch

from grounding_lab import data, fused
from grounding_lab.config import get_preset
from grounding_lab.patterns import build_patterns
from grounding_lab.seed import init_weights

ROOT = Path(__file__).resolve().parents[2]
FIXTURE = Path(__file__).with_name("portable_weights.npz")
DATA = ROOT / "data" / "dataset_v1.json"
EPOCHS = 150

pytestmark = [pytest.mark.skipif(not fused.available(name="portable"), reason="no C++ compiler"),
              pytest.mark.skipif(platform.machine() != "x86_64", reason="the fixture is x86-64's")]


def short_training(build, march=None, dtype=torch.float64):
    """Four default-preset networks, stages II and III's patterns, EPOCHS epochs of the fused trainer."""
    config = replace(get_preset("default", data_path=str(DATA)), dtype=str(dtype).split(".")[1])
    ds = data.load_dataset(config.data_path)
    lo, hi = data.normalisation_limits(ds, config)
    pats = build_patterns(ds, data.stage_sequences(ds, (2, 3)), config, lo, hi)
    w_in, w_out = init_weights(range(4), config.hidden, config.init_range, dtype)
    cast = lambda t: t.to(dtype).numpy()
    n = pats.static.shape[0]
    batch = fused.Batch(w_in.numpy(), w_out.numpy(), cast(pats.static), cast(pats.joints), cast(pats.targets),
                        cast(pats.mask), np.zeros(4, np.int32), np.full(4, n, np.int32), config,
                        learning_rate=config.learning_rate, momentum=config.momentum, mse_threshold=-1.0,
                        motor_threshold=-1.0, max_epochs=EPOCHS, curve_every=10, layout=pats.layout,
                        build=build, march=march)
    batch.run(EPOCHS + 1)
    return {"w_in": batch.w_in, "w_out": batch.w_out, "mse_end": batch.mse_end}


def same_bits(a, b):
    return all(np.array_equal(a[k].view(np.uint8), b[k].view(np.uint8)) for k in ("w_in", "w_out", "mse_end"))


@pytest.fixture(scope="module")
def portable():
    return short_training("portable")


def test_the_portable_build_equals_the_committed_fixture_to_the_last_bit(portable):
    fixture = np.load(FIXTURE)
    assert np.abs(portable["w_in"] - np.load(FIXTURE)["w_in"]).max() < 1e-3     # the same training at all
    assert same_bits(portable, fixture), \
        f"max difference {max(np.abs(portable[k] - fixture[k]).max() for k in ('w_in', 'w_out')):.3g}"


@pytest.mark.parametrize("march", ["x86-64", "x86-64-v2", "x86-64-v3"])
def test_the_compile_target_does_not_move_the_portable_result(portable, march):
    if march == "x86-64-v3" and not {"avx2", "fma"} <= set(fused._cpu_signature().split()):
        pytest.skip("this CPU cannot run x86-64-v3 code")
    assert same_bits(short_training("portable", march), portable)


def test_float32_is_portable_too():
    assert same_bits(short_training("portable", "x86-64-v2", torch.float32),
                     short_training("portable", None, torch.float32))


def test_the_native_build_trains_the_same_networks_within_a_tolerance(portable):
    if not fused.available(name="native"):
        pytest.skip("the native build does not compile here")
    native = short_training("native")
    np.testing.assert_allclose(native["w_in"], portable["w_in"], atol=1e-6)
    np.testing.assert_allclose(native["mse_end"], portable["mse_end"], rtol=1e-6)


def test_an_unknown_build_is_refused_naming_it(monkeypatch):
    monkeypatch.setenv(fused.BUILD_VARIABLE, "fastest")
    with pytest.raises(fused.FusedUnavailable, match="GROUNDING_LAB_BUILD='fastest' is not a build"):
        fused.build_name()


if __name__ == "__main__" and sys.argv[1:] == ["--write"]:
    np.savez(FIXTURE, **short_training("portable"))
    print(f"wrote {FIXTURE}")
