"""Start the graph's nodes, wait until they are up, keep them running (scripts/run_graph.sh).

The nodes (icub_ros.graph.NODES) start with config/graph.yaml, a model's params file and the
user's on top (icub_graph.launch), and are supervised (icub_graph.supervisor). Ctrl-C or SIGTERM
stops every node by its own PID (exit 0); a second one while stopping changes nothing. A node
past its restarts stops the graph (exit 1). Environment: GRAPH_LOG_DIR (logs, default out/logs),
GRAPH_READY_FILE (touched once up), GROUNDING_CHECKPOINT, GROUNDING_STEP_PERIOD, ICUB_TEACH_DIR
(--teach: where taught models live, default ~/.local/share/icub_grounding/taught).
"""
from __future__ import annotations

import os
import signal
import sys
import time
from dataclasses import replace
from pathlib import Path

import rclpy
from rclpy.signals import SignalHandlerOptions

from icub_ros import paths, transport

from .cli import Parser, guarded
from .client import GraphClient
from .launch import LOG_LEVELS, GraphConfig
from .model import ensure_checkpoint, model_for
from .supervisor import Supervisor

POLL_S = 0.1
UP_TIMEOUT_S = 60.0


def say(line: str) -> None:
    print(line, file=sys.stderr if ' exited ' in line or 'did not' in line else sys.stdout, flush=True)


def parse(argv):
    parser = Parser(prog='run_graph', description=__doc__.splitlines()[0])
    parser.add_argument('--checkpoint', default=os.environ.get('GROUNDING_CHECKPOINT', ''),
                        help='a checkpoint (.pt); a taught one brings its data set (model.dataset.json)')
    parser.add_argument('--model', default='', help="a model's params file (config/many_to_many.yaml), "
                        'or a checkpoint (.pt) as --checkpoint')
    parser.add_argument('--step-period', type=float, default=os.environ.get('GROUNDING_STEP_PERIOD') or None)
    parser.add_argument('--log-level', default='info', help=', '.join(LOG_LEVELS))
    parser.add_argument('--params-file', default='', help="a user's YAML layered on top")
    parser.add_argument('--max-restarts', type=int, default=5, help='per node (0: a death stops the graph)')
    parser.add_argument('--sim-time', action='store_true', help="every node on the bridge's /clock")
    parser.add_argument('--robot', default='sim', help='sim (the bridge) or real (icub_real_adapter, '
                        'config/real_icub.yaml)')
    parser.add_argument('--teach', action='store_true', help='also word_teacher: new words taught live '
                        '(scripts/teach.sh) into a working copy of the model under ICUB_TEACH_DIR')
    args = parser.parse_args(argv)
    if args.max_restarts < 0:
        parser.error(f'--max-restarts needs a count, not {args.max_restarts}')
    return args


class StopSignal:
    """SIGINT / SIGTERM set a flag the supervision loop checks (a second one is ignored)."""

    def __init__(self):
        self.received = False
        for sig in (signal.SIGINT, signal.SIGTERM):
            signal.signal(sig, self._on_signal)

    def _on_signal(self, _signum, _frame) -> None:
        self.received = True


def wait_up(supervisor: Supervisor, stop: StopSignal) -> bool:
    """The nodes on the graph within UP_TIMEOUT_S, seen by a client of our own that then leaves."""
    transport.use_graph_profile()
    rclpy.init(signal_handler_options=SignalHandlerOptions.NO)
    client = GraphClient('run_graph_wait')
    try:
        deadline = time.monotonic() + UP_TIMEOUT_S
        while time.monotonic() < deadline and not stop.received:
            if not supervisor.poll():
                return False
            if not client.missing_nodes(supervisor.nodes, 0.5):
                return True
        return False
    finally:
        client.close()
        rclpy.try_shutdown()


def teaching_copy(checkpoint: Path, model) -> Path:
    """The model lessons replace: a copy of `checkpoint` under the teaching folder, made the
    first time; later runs start from it, with every word taught so far."""
    from word_teacher import lesson
    name = Path(model.params_file).stem if model.params_file else 'default'
    working = teach_dir() / name / 'model.pt'
    if lesson.prepare(working, checkpoint):
        say(f'run_graph: teaching a copy of {checkpoint}')
    else:
        say(f'run_graph: teaching {working} (taught so far: {", ".join(lesson.taught_words(working)) or "none"}; '
            'scripts/teach.sh --undo goes back a lesson)')
    return working


def chosen_model(params_file: str, checkpoint: str):
    """(model, the checkpoint asked for): a checkpoint that carries its data set (a taught
    model.pt's model.dataset.json, every word taught so far) runs with it, not the params'."""
    from word_teacher import lesson
    model = model_for(params_file)
    asked = checkpoint or model.checkpoint
    if asked and lesson.carried(Path(asked)).is_file():
        model = replace(model, dataset=lesson.carried(Path(asked)))
    return model, asked


def teach_dir() -> Path:
    """Where taught models live: ICUB_TEACH_DIR, else the user's data folder."""
    base = os.environ.get('XDG_DATA_HOME') or Path.home() / '.local' / 'share'
    return Path(os.environ.get('ICUB_TEACH_DIR') or Path(base) / 'icub_grounding' / 'taught')


def _main(argv=None) -> int:
    args = parse(sys.argv[1:] if argv is None else argv)
    stop = StopSignal()   # before anything starts: a Ctrl-C during the start is a clean stop too
    if args.model.endswith('.pt'):
        args.model, args.checkpoint = '', args.model
    config = GraphConfig(model_params=args.model, user_params=args.params_file, step_period=args.step_period,
                         log_level=args.log_level, sim_time=args.sim_time, robot=args.robot)
    config.check()
    model, asked = chosen_model(args.model, args.checkpoint)
    checkpoint = ensure_checkpoint(asked, model.dataset)
    if args.teach:
        checkpoint = teaching_copy(checkpoint, model)
    config = GraphConfig(**{**config.__dict__, 'checkpoint': str(checkpoint), 'teach': args.teach,
                            'dataset': str(model.dataset)})
    say(f'run_graph: model {checkpoint}')
    log_dir = Path(os.environ.get('GRAPH_LOG_DIR') or paths.CHECKOUT / 'out' / 'logs')
    supervisor = Supervisor(config, dict(os.environ), log_dir, max_restarts=args.max_restarts, say=say)
    status = 0
    try:
        supervisor.start()
        if not wait_up(supervisor, stop):
            if not stop.received:
                print(f'run_graph: the graph did not come up; see {log_dir}', file=sys.stderr)
                return 1
        else:
            try_this = ('scripts/place.sh KNIFE; ' if config.robot == 'sim' else 'a tool on the table; ') + \
                'scripts/say.sh "USE KNIFE"'
            say(f'run_graph: graph is up (ROS_DOMAIN_ID={os.environ.get("ROS_DOMAIN_ID", "0")}); try: {try_this}')
            if os.environ.get('GRAPH_READY_FILE'):
                Path(os.environ['GRAPH_READY_FILE']).touch()
        while not stop.received:
            if not supervisor.poll():
                status = 1 if supervisor.failed else 0
                break
            time.sleep(POLL_S)
    finally:
        supervisor.stop()
        say('run_graph: stopped')
    return status


main = guarded(_main, 'run_graph')

if __name__ == '__main__':
    sys.exit(main())
