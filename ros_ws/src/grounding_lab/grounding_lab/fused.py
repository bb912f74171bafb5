"""The fused CPU trainer: fused.cpp, built once with the system's g++ and called through ctypes.

One call runs a chunk of epochs for every network of a batch: forward, exact BPTT, the
stopping test and the momentum/Adam update, network by network, so each network's weights
and activations stay in the L1/L2 cache (docs/network.md has the measured gain). Networks may
differ in their sequences (each reads its own slice of the pattern arrays), learning rate,
momentum and stopping thresholds: folds, null models and grid points train as one batch.

Two builds (docs/network.md, "Portable results"):

- `portable`, the default: no -ffast-math, no FMA contraction, no reordered reductions and no
  libm call in the arithmetic, for the generic x86-64 target. The same inputs give the same
  bits on every x86-64 CPU, so results/ reproduces to the number on another machine.
- `native`: -march=native -ffast-math, faster (scripts/bench_train.sh prints both), but the
  compiler may reorder sums differently on each CPU. Chosen with GROUNDING_LAB_BUILD=native
  (the scripts' --fast).

The library is built on first use into ~/.cache/grounding_lab (or $GROUNDING_LAB_CACHE), keyed
by the source, the flags and (native build) the CPU, and scripts/setup.sh builds it ahead:

    python -m grounding_lab.fused      # build (if needed) and print the library's path
"""
import ctypes
import hashlib
import os
import platform
import shutil
import subprocess
import sys
import tempfile
from pathlib import Path

import numpy as np

SOURCE = Path(__file__).with_name("fused.cpp")
COMMON_FLAGS = ["-O3", "-fopenmp", "-shared", "-fPIC", "-std=c++17"]
BUILD_FLAGS = {
    # -fno-trapping-math changes no value (it lets the clamp in fused.cpp's logistic vectorise).
    "portable": ["-march=x86-64", "-mtune=generic", "-ffp-contract=off", "-fno-fast-math", "-fno-trapping-math",
                 "-DFUSED_PORTABLE"],
    "native": ["-march=native", "-ffast-math"],
}
DEFAULT_BUILD = "portable"
BUILD_VARIABLE = "GROUNDING_LAB_BUILD"
ABI = 2


class FusedUnavailable(RuntimeError):
    """No C++ compiler, or the build failed: the torch trainer (bptt.py) is used instead."""


def build_name(name=None):
    """The build training uses: `name`, else $GROUNDING_LAB_BUILD, else portable."""
    name = name or os.environ.get(BUILD_VARIABLE) or DEFAULT_BUILD
    if name not in BUILD_FLAGS:
        raise FusedUnavailable(f"{BUILD_VARIABLE}={name!r} is not a build: use one of {', '.join(BUILD_FLAGS)}")
    return name


# The x86-64 levels by the CPU flags each needs beyond the last (gcc's -march=x86-64-vN).
MARCH_LEVELS = (("x86-64-v3", {"avx", "avx2", "bmi1", "bmi2", "f16c", "fma", "movbe", "xsave"}),
                ("x86-64-v2", {"cx16", "lahf_lm", "popcnt", "sse4_1", "sse4_2", "ssse3"}))


def portable_march():
    """The widest x86-64 level this CPU runs (None off x86-64): the portable build's vector
    width only, never its result (test_portable_build.py holds x86-64, -v2 and -v3 to the
    same bits)."""
    if platform.machine() not in ("x86_64", "AMD64"):
        return None
    have = set(_cpu_signature().split())
    for k, (level, _) in enumerate(MARCH_LEVELS):
        if all(extra <= have for _, extra in MARCH_LEVELS[k:]):
            return level
    return "x86-64"


def flags(name=None, march=None):
    """The compiler flags of a build; `march` replaces the portable build's target (by default
    the widest level this CPU runs; the test builds x86-64-v2 and x86-64-v3)."""
    build_flags = list(BUILD_FLAGS[build_name(name)])
    if build_name(name) == "portable" and march is None:
        march = portable_march()
    if march is not None:
        build_flags = [f"-march={march}" if f.startswith("-march=") else f for f in build_flags]
    elif build_name(name) == "portable":        # not x86-64: the compiler's own target
        build_flags = [f for f in build_flags if not f.startswith(("-march=", "-mtune="))]
    return COMMON_FLAGS + build_flags


def _cpu_signature():
    try:
        flags = next(line for line in Path("/proc/cpuinfo").read_text().splitlines() if line.startswith("flags"))
    except (OSError, StopIteration):
        flags = platform.processor()
    return flags


def layout_flags(layout=None):
    """-D flags giving fused.cpp the network's sizes (data.Layout; default: the default lexicon's)."""
    from .data import STEPS, default_layout
    lay = layout or default_layout()
    # fused.cpp holds a padded output / motor layer in one GCC vector type: a power of two.
    pad = lambda n, least: max(least, 1 << (n - 1).bit_length())
    sizes = {"N_IN": lay.n_in, "N_OUT": lay.n_out, "STEPS": STEPS, "JOINTS": lay.n_joint,
             "IN_JOINTS": lay.in_joints.start, "IN_STATE": lay.in_state.start, "OUT_JOINTS": lay.out_joints.start,
             "OUT_PADDED": pad(lay.n_out, 64), "JOINTS_PADDED": pad(lay.n_joint, 8)}
    return [f"-DLAYOUT_{k}={v}" for k, v in sizes.items()]


def library_path(layout=None, name=None, march=None):
    all_flags = flags(name, march) + layout_flags(layout)
    # Only the native build depends on the CPU it is compiled on.
    cpu = _cpu_signature() if build_name(name) == "native" else ""
    key = hashlib.sha256(SOURCE.read_bytes() + " ".join(all_flags).encode() + cpu.encode()).hexdigest()[:16]
    cache = Path(os.environ.get("GROUNDING_LAB_CACHE", Path.home() / ".cache" / "grounding_lab"))
    return cache / f"fused-{build_name(name)}-{key}.so"


def build(layout=None, name=None, march=None):
    """Compile fused.cpp for this layout and build unless a library for this source, these
    flags (and, native, this CPU) exists (one library per lexicon layout and build)."""
    path = library_path(layout, name, march)
    if path.is_file():
        return path
    compiler = os.environ.get("CXX", "g++")
    if shutil.which(compiler) is None:
        raise FusedUnavailable(f"no C++ compiler {compiler!r} on PATH to build {SOURCE.name}")
    path.parent.mkdir(parents=True, exist_ok=True)
    with tempfile.NamedTemporaryFile(dir=path.parent, suffix=".so", delete=False) as tmp:
        tmp_path = Path(tmp.name)
    r = subprocess.run([compiler, *flags(name, march), *layout_flags(layout), "-o", str(tmp_path), str(SOURCE)],
                       capture_output=True, text=True)
    if r.returncode != 0:
        tmp_path.unlink(missing_ok=True)
        raise FusedUnavailable(f"building {SOURCE.name} failed:\n{r.stderr[-2000:]}")
    tmp_path.replace(path)          # atomic: a concurrent build never loads half a file
    return path


_libs = {}


def library(layout=None, name=None, march=None):
    path = library_path(layout, name, march)
    if path not in _libs:
        lib = ctypes.CDLL(str(build(layout, name, march)))
        if lib.fused_abi_version() != ABI:
            raise FusedUnavailable(f"{path} has ABI {lib.fused_abi_version()}, expected {ABI}")
        lay = layout
        if lay is None:
            from .data import default_layout
            lay = default_layout()
        if (lib.fused_layout_n_in(), lib.fused_layout_n_out()) != (lay.n_in, lay.n_out):
            raise FusedUnavailable(f"{path} was built for {lib.fused_layout_n_in()} inputs and "
                                   f"{lib.fused_layout_n_out()} outputs, not this layout's {lay.n_in}, {lay.n_out}")
        _libs[path] = lib
    return _libs[path]


def available(layout=None, name=None):
    try:
        library(layout, name)
        return True
    except (FusedUnavailable, OSError):
        return False


_P = ctypes.c_void_p


class _Shared(ctypes.Structure):      # fused.cpp's struct Shared, field for field
    _fields_ = [("n_networks", ctypes.c_int), ("hidden", ctypes.c_int), ("seq_start", _P), ("seq_count", _P),
                ("closed_loop", ctypes.c_int), ("classic", ctypes.c_int), ("adam", ctypes.c_int),
                ("motor_weighted", ctypes.c_int), ("motor_loss_weight", ctypes.c_double),
                ("beta1", ctypes.c_double), ("beta2", ctypes.c_double), ("eps", ctypes.c_double),
                ("learning_rate", _P), ("momentum", _P), ("mse_threshold", _P), ("motor_threshold", _P),
                ("epoch_begin", ctypes.c_int), ("epoch_end", ctypes.c_int), ("max_epochs", ctypes.c_int),
                ("curve_every", ctypes.c_int), ("curve_rows", ctypes.c_int)]


def _ptr(a):
    return a.ctypes.data_as(_P)


class Batch:
    """The state of K networks under training: weights, optimiser moments, stopping flags.

    statics (Ntot, n_in + 1), joints (Ntot, 13, J), targets, mask (Ntot, n_out): every group's
    sequences, concatenated; network k trains on rows seq_start[k] : seq_start[k] + seq_count[k].
    layout: the lexicon's data.Layout the library is built for (default: the default lexicon's).
    Per-network arrays (K,): learning_rate, momentum, mse_threshold, motor_threshold (< 0: none).
    """

    def __init__(self, w_in, w_out, statics, joints, targets, mask, seq_start, seq_count, config,
                 learning_rate, momentum, mse_threshold, motor_threshold, max_epochs, curve_every, layout=None,
                 build=None, march=None):
        self.layout = layout
        self.build, self.march = build_name(build), march
        self.dtype = np.dtype(w_in.dtype)
        if self.dtype not in (np.float32, np.float64):
            raise ValueError(f"fused trainer runs float32 or float64, not {self.dtype}")
        arr = lambda a, dt=self.dtype: np.ascontiguousarray(a, dtype=dt)
        self.w_in, self.w_out = arr(w_in).copy(), arr(w_out).copy()
        K, H = self.w_in.shape[0], self.w_in.shape[2]
        if H > 64:
            raise ValueError(f"fused trainer supports up to 64 hidden units, not {H}")
        self.statics, self.joints, self.targets, self.mask = arr(statics), arr(joints), arr(targets), arr(mask)
        from .data import default_layout
        lay = layout or default_layout()
        if self.statics.shape[1] != lay.n_in + 1 or self.targets.shape[1] != lay.n_out or \
                self.w_in.shape[1] != lay.n_in + 1 or self.w_out.shape[2] != lay.n_out:
            raise ValueError(f"patterns/weights ({self.statics.shape[1]} inputs, {self.targets.shape[1]} outputs) "
                             f"do not fit the layout ({lay.n_in} + bias, {lay.n_out})")
        self.seq_start, self.seq_count = arr(seq_start, np.int32), arr(seq_count, np.int32)
        self.m_in, self.m_out = np.zeros_like(self.w_in), np.zeros_like(self.w_out)
        self.v_in, self.v_out = np.zeros_like(self.w_in), np.zeros_like(self.w_out)
        per_net = lambda v: arr(np.broadcast_to(np.asarray(v, float), (K,)), np.float64)
        self.learning_rate, self.momentum = per_net(learning_rate), per_net(momentum)
        self.mse_threshold, self.motor_threshold = per_net(mse_threshold), per_net(motor_threshold)
        self.active = np.ones(K, np.uint8)
        self.converged = np.zeros(K, np.uint8)
        self.epochs = np.full(K, max_epochs, np.int32)
        self.mse_start, self.mse_end, self.motor_end = (np.zeros(K, self.dtype) for _ in range(3))
        self.curve_rows = max_epochs // curve_every + 1
        self.curve = np.zeros((self.curve_rows, K), self.dtype)
        self.max_epochs, self.epoch = max_epochs, 0
        b1, b2 = config.adam_betas
        self.shared = _Shared(K, H, _ptr(self.seq_start), _ptr(self.seq_count), int(config.closed_loop_training),
                              int(config.classic_jordan), int(config.optimizer == "adam"),
                              int(config.motor_loss_weight != 1.0), config.motor_loss_weight, b1, b2, 1e-8,
                              _ptr(self.learning_rate), _ptr(self.momentum), _ptr(self.mse_threshold),
                              _ptr(self.motor_threshold), 0, 0, max_epochs, curve_every, self.curve_rows)

    def run(self, epochs, threads=1):
        """Train every active network for up to `epochs` more epochs (the last one, max_epochs,
        only evaluates). Returns the number of epochs advanced."""
        end = min(self.epoch + epochs, self.max_epochs + 1)
        self.shared.epoch_begin, self.shared.epoch_end = self.epoch, end
        lib = library(self.layout, self.build, self.march)
        fn = lib.fused_train_f32 if self.dtype == np.float32 else lib.fused_train_f64
        fn(ctypes.byref(self.shared), _ptr(self.statics), _ptr(self.joints), _ptr(self.targets), _ptr(self.mask),
           _ptr(self.w_in), _ptr(self.w_out), _ptr(self.m_in), _ptr(self.m_out), _ptr(self.v_in), _ptr(self.v_out),
           _ptr(self.active), _ptr(self.converged), _ptr(self.epochs), _ptr(self.mse_start), _ptr(self.mse_end),
           _ptr(self.motor_end), _ptr(self.curve), ctypes.c_int(threads))
        advanced, self.epoch = end - self.epoch, end
        return advanced

    @property
    def done(self):
        return self.epoch > self.max_epochs or not self.active.any()

    def last_epoch(self):
        """The last epoch any network computed (where a joint loop over networks would stop)."""
        stopped = np.where(self.converged.astype(bool), self.epochs, self.max_epochs)
        return int(min(stopped.max(), self.epoch - 1))


def main(argv=None):
    import argparse
    p = argparse.ArgumentParser(prog="python -m grounding_lab.fused", description="Build the fused trainer (if "
                                "needed) and print the library's path.")
    p.add_argument("build", nargs="?", choices=tuple(BUILD_FLAGS), help=f"default: ${BUILD_VARIABLE}, else portable")
    a = p.parse_args(argv)
    try:
        print(build(name=a.build))
    except FusedUnavailable as err:
        print(f"fused: {err}", file=sys.stderr)
        return 1
    return 0


if __name__ == "__main__":
    sys.exit(main())
