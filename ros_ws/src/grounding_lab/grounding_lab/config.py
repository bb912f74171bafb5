"""One dataclass holds every knob of a run; presets are named instances of it.

A checkpoint stores `asdict(config)`, so a run can always be rebuilt from its file.
"""
from dataclasses import asdict, dataclass, fields, replace

# Output groups a stage can train; the order is the output layer's order.
OUTPUT_GROUPS = ("action", "object", "joints", "features")


@dataclass(frozen=True)
class Config:
    preset: str = "default"
    data_path: str = "data/dataset_v1.json"
    seeds: int = 25
    first_seed: int = 0
    hidden: int = 13
    init_range: float = 0.1            # weights ~ U[-init_range, init_range] (paper)
    max_epochs: int = 10_000           # per stage (paper)
    mse_threshold: float = 0.001       # stop when MSE over the trained outputs <= this (paper)
    motor_mse_threshold: float | None = None  # and, if set, the motor outputs' MSE <= this
    # Weight update from the batch gradient: "momentum" (classic BP, v = m v - lr g) or
    # "adam" (per-weight step sizes; adam_betas used, momentum ignored).
    optimizer: str = "momentum"
    learning_rate: float = 0.05
    momentum: float = 0.9
    adam_betas: tuple = (0.9, 0.999)
    # Gradient weight of the 7 motor outputs against the 42 word/feature outputs (1 = plain MSE).
    motor_loss_weight: float = 1.0
    # Joint normalisation (Eq. 4): "urdf" = the dataset's limits; "data" = per-joint
    # min/max over the data set widened by norm_margin of the range on each side.
    normalisation: str = "urdf"
    norm_margin: float = 0.1
    norm_min_range: float = 0.05       # rad; keeps an almost still joint from blowing up
    # Proprioception during training: teacher forcing (recorded joints) or the net's own
    # motor output fed back (closed loop, as the robot runs), plus Gaussian input noise.
    closed_loop_training: bool = False
    proprio_noise: float = 0.0
    # "Classic" Jordan training: the fed-back units (state, and the joints in closed loop) are
    # plain inputs, so no gradient is carried back through them (one-step gradient, as Jordan
    # 1986 trained). False: exact BPTT through all 12 steps. E.g. replace(config, classic_jordan=True).
    classic_jordan: bool = False
    # Which sequences each stage trains on (by sequence stage) and which outputs carry an
    # error for a sequence of a given stage.
    stage_sets: tuple = ((1,), (2,), (2, 3))
    # Stage I: "paired" = the file's stage I sequences (each action with its own tool's
    # features); "split" = Sect. 5.1, actions with the vision silent and objects with the arm
    # still, trained teacher-forced (stage_one.py says why).
    stage_one: str = "paired"
    trained_outputs: tuple = (("joints", "features"),
                              ("action", "object", "joints", "features"),
                              ("action", "object", "joints", "features"))
    # What the action-word output targets for "USE KNIFE": "input" (USE, the word heard,
    # as stage II names the word heard), "basic" (CHOP) or "both" (USE and CHOP at 1).
    abstract_word_target: str = "input"
    num_threads: int = 1                # fused, 2 threads: 1.6-1.9x idle; reproduce.sh runs 4 processes instead
    dtype: str = "float32"            # float64 for exactness tests; float32 halves memory traffic
    device: str = "cpu"                # "cuda": train on the GPU (torch BPTT there), when torch sees one

    def __post_init__(self):
        if self.normalisation not in ("urdf", "data"):
            raise ValueError(f"normalisation must be 'urdf' or 'data', not {self.normalisation!r}")
        if self.abstract_word_target not in ("input", "basic", "both"):
            raise ValueError(f"abstract_word_target must be input/basic/both, not {self.abstract_word_target!r}")
        if self.stage_one not in ("paired", "split"):
            raise ValueError(f"stage_one must be 'paired' or 'split', not {self.stage_one!r}")
        if self.optimizer not in ("momentum", "adam"):
            raise ValueError(f"optimizer must be 'momentum' or 'adam', not {self.optimizer!r}")
        if self.device not in ("cpu", "cuda"):
            raise ValueError(f"device must be 'cpu' or 'cuda', not {self.device!r}")
        if self.dtype not in ("float64", "float32"):
            raise ValueError(f"dtype must be float64 or float32, not {self.dtype!r}")
        for groups in self.trained_outputs:
            bad = set(groups) - set(OUTPUT_GROUPS)
            if bad:
                raise ValueError(f"unknown output group(s) {sorted(bad)}; known: {OUTPUT_GROUPS}")
        if len(self.stage_sets) != 3 or len(self.trained_outputs) != 3:
            raise ValueError("stage_sets and trained_outputs need one entry per stage (3)")

    def to_dict(self):
        return asdict(self)

    @classmethod
    def from_dict(cls, d):
        known = {f.name for f in fields(cls)}
        unknown = set(d) - known
        if unknown:
            raise ValueError(f"unknown config field(s) {sorted(unknown)}")
        d = dict(d)
        for key in ("stage_sets", "trained_outputs"):   # JSON turns tuples into lists
            if key in d:
                d[key] = tuple(tuple(x) for x in d[key])
        if "adam_betas" in d:
            d["adam_betas"] = tuple(d["adam_betas"])
        return cls(**d)


# The paper as written: URDF normalisation, teacher-forced proprioception, stop on the MSE
# over every trained output.
PAPER = Config(preset="paper", normalisation="urdf", closed_loop_training=False,
               proprio_noise=0.0, motor_mse_threshold=None, optimizer="momentum",
               learning_rate=0.05, momentum=0.9, motor_loss_weight=1.0, stage_one="split")

# Reaches the closed-loop accuracy targets; each difference from PAPER is argued in
# docs/network.md.
DEFAULT = Config(preset="default", normalisation="data", closed_loop_training=True,
                 proprio_noise=0.0, motor_mse_threshold=0.0025, optimizer="adam",
                 learning_rate=0.01, motor_loss_weight=4.0, stage_one="split")

PRESETS = {"paper": PAPER, "default": DEFAULT}


def get_preset(name, **overrides):
    if name not in PRESETS:
        raise ValueError(f"unknown preset {name!r}; choose one of {sorted(PRESETS)}")
    return replace(PRESETS[name], **{k: v for k, v in overrides.items() if v is not None})
