"""Each node's command line: the graph's one params file, the model's and the user's on top,
the step period in force and the arm's move time that goes with it.

run_graph.sh (icub_graph.run), the tests and the benchmarks start the nodes from here, so a
node gets the same arguments however the graph is started.
"""
from __future__ import annotations

import sys
from dataclasses import dataclass, field
from pathlib import Path

from icub_ros.graph import NODES, load_params, params_file

from .cli import UsageError
from .timing import STEP_PERIOD_S, arm_move_time

LOG_LEVELS = ('debug', 'info', 'warn', 'error', 'fatal')
ROBOTS = ('sim', 'real')
# --robot real: the adapter to yarp-devices-ros2 stands where the bridge stands, with its file.
REAL_ADAPTER = 'icub_real_adapter'
REAL_PARAMS_FILE = 'config/real_icub.yaml'
# --teach: the teaching node, last (it needs the network's checkpoint in place).
TEACHER = 'word_teacher'


def executable(name: str) -> str:
    """A node's (or tool's) executable: a path as given; a name, the one beside this Python
    (the venv's), else on PATH."""
    if '/' in name:
        return name
    beside = Path(sys.executable).with_name(name)
    return str(beside) if beside.exists() else name


@dataclass(frozen=True)
class GraphConfig:
    checkpoint: str = ''                  # the network's; '' leaves its parameter as the files say
    model_params: str | Path = ''         # a model's params file (config/many_to_many.yaml)
    user_params: str | Path = ''          # a user's YAML, layered last
    step_period: float | None = None      # s; None: as the params files say, else the runner's
    log_level: str = 'info'
    sim_time: bool = False
    namespace: str = ''                   # '/robot1': every node under it (__ns)
    extra: dict = field(default_factory=dict)   # node -> more ROS arguments, given last
    robot: str = 'sim'                    # 'real': icub_real_adapter in place of icub_bridge
    teach: bool = False                   # word_teacher too, teaching `checkpoint` (run_graph.sh --teach)
    dataset: str = ''                     # the model's data set, for word_teacher ('' the installed one)

    def check(self) -> None:
        """UsageError naming a bad setting (before anything starts)."""
        if self.log_level.lower() not in LOG_LEVELS:
            raise UsageError(f'--log-level must be {", ".join(LOG_LEVELS)}, not {self.log_level!r}')
        for kind, path in (('params', self.user_params), ('model params', self.model_params)):
            if path and not Path(path).is_file():
                raise UsageError(f'no {kind} file {path}')
            if path:
                self._check_yaml(kind, path)
        if self.step_period is not None and not 0.02 <= self.step_period <= 10.0:
            raise UsageError(f'--step-period must be between 0.02 and 10 s, not {self.step_period:g}')
        if self.robot not in ROBOTS:
            raise UsageError(f'--robot must be {" or ".join(ROBOTS)}, not {self.robot!r}')
        if self.robot == 'real' and self.sim_time:
            raise UsageError('--sim-time follows the simulator\'s /clock; a real robot has none')

    def nodes(self) -> tuple[str, ...]:
        """The graph's nodes in start order: the robot's driver first."""
        nodes = NODES if self.robot == 'sim' else (REAL_ADAPTER,) + NODES[1:]
        return nodes + ((TEACHER,) if self.teach else ())

    @staticmethod
    def _check_yaml(kind: str, path) -> None:
        """UsageError naming a params file that is not a ROS params YAML (a mapping of node
        sections), before any node is started with it."""
        try:
            load_params(path)
        except Exception as err:  # noqa: BLE001 - yaml's errors and a wrong shape alike
            raise UsageError(f'{kind} file {path} is not a ROS params YAML ({type(err).__name__})') from None

    def params_files(self) -> list[Path]:
        robot = [params_file().with_name(Path(REAL_PARAMS_FILE).name)] if self.robot == 'real' else []
        return [params_file()] + robot + [Path(p) for p in (self.model_params, self.user_params) if p]

    def step_period_in_force(self) -> float:
        """The network's step period: as asked, else the last params file that sets it, else
        the runner's own."""
        if self.step_period is not None:
            return float(self.step_period)
        period = STEP_PERIOD_S
        for path in self.params_files():
            period = float(load_params(path).get('grounding_net', {}).get('step_period', period))
        return period

    def arguments(self, name: str) -> list[str]:
        args = ['--ros-args']
        for path in self.params_files():
            args += ['--params-file', str(path)]
        args += ['--log-level', self.log_level.lower(), '-p', f'use_sim_time:={str(self.sim_time).lower()}']
        if self.namespace:
            args += ['-r', f'__ns:={self.namespace}']
        period = self.step_period_in_force()
        if name == 'icub_bridge':
            args += ['-p', f'arm_move_time:={arm_move_time(period)}']
        elif name == REAL_ADAPTER:
            args += ['-p', f'move_time:={arm_move_time(period)}']
        elif name == 'grounding_net':
            args += ['-p', f'step_period:={period}']
            if self.checkpoint:
                args += ['-p', f'checkpoint:={self.checkpoint}']
        elif name == TEACHER:
            args += ['-p', f'step_period:={period}', '-p', f'checkpoint:={self.checkpoint}']
            if self.dataset:
                args += ['-p', f'dataset:={self.dataset}']
        return args + list(self.extra.get(name, ()))

    def command(self, name: str) -> list[str]:
        return [executable(name), *self.arguments(name)]


__all__ = ['NODES', 'GraphConfig', 'LOG_LEVELS', 'REAL_ADAPTER', 'ROBOTS', 'TEACHER', 'executable']
