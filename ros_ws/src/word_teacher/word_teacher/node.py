"""word_teacher: teach the running robot a new word, with no restart.

Wiring only; the rules are request.py, demonstration.py and lesson.py. A request on
`grounding/teach` is checked against the lexicon the robot runs and planned (IK) in a worker
thread; then a timer walks the arm through the demonstration on `icub/right_arm/command`,
recording `icub/joint_states` and `object_detector/features` at each step; then the worker
grows the network, learns with rehearsal and renames the grown model over the running
checkpoint, which the grounding node swaps in (grounding_net.swap). Each change of state goes
out on `grounding/teaching` as one JSON line; `taught` only once the grounding node has said
it runs the new model (its `model` status), `refused` with the reason for a request that
changed nothing. One lesson at a time, never while the robot carries out a command.
"""
from __future__ import annotations

import json
import threading
import time
from pathlib import Path

import numpy as np
from rclpy.node import Node
from sensor_msgs.msg import JointState
from std_msgs.msg import Float32MultiArray, String
from trajectory_msgs.msg import JointTrajectory

from grounding_lab.numpy_net import model_id
from icub_ros import paths, qos, topics
from icub_ros.node_main import StartupError, main_for
from icub_ros.params import declare
from icub_sim.robot import ARM_JOINTS

from . import lesson
from .demonstration import Demonstration, DemoTimes, Planner
from .request import TeachError, TeachRequest, UndoRequest, check_words, parse_request

TICK_S = 0.02
SWAP_WAIT_S = 10.0     # the grounding node polls its checkpoint each second: it loads within ~2 s
BUSY_STATES = ('accepted', 'executing')


class WordTeacher(Node):
    def __init__(self):
        super().__init__('word_teacher')
        param = lambda name, default, text, **kw: declare(self, name, default, text, **kw)  # noqa: E731
        self.checkpoint = Path(param('checkpoint', '', "the running model's checkpoint, which lessons replace "
                                     '(run_graph.sh --teach gives the working copy under the teaching folder)'))
        self.base_dataset = param('dataset', '', "the grounding node's data set; empty: the installed "
                                  'data/dataset_v1.json') or str(paths.share_file('grounding_net', paths.DATASET))
        self.seed = param('seed', 'best', "the checkpoint's seed the grounding node runs: 'best' or a number")
        self.model = param('model', 'iCubGazeboV2_7', 'icub-models robot: the kinematics a demonstration is planned on')
        base = DemoTimes()
        self.times = DemoTimes(step_period=param('step_period', base.step_period, 's between demonstration steps',
                                                 minimum=0.02, maximum=10.0))
        if not str(self.checkpoint) or not self.checkpoint.is_file():
            raise StartupError(f'no checkpoint to teach at {str(self.checkpoint)!r} (run_graph.sh --teach makes one)')
        self.lesson: str | None = None          # the word being taught (or 'undo'), None when idle
        self.lesson_started = 0.0
        self.demo: Demonstration | None = None
        self.awaited_model: tuple | None = None  # (model id, status to publish, deadline)
        self.command_state: str | None = None
        self.joints = self.joints_at = self.features = self.features_at = None

        self.arm_publisher = self.create_publisher(JointState, topics.ARM_COMMAND, qos.COMMAND)
        self.teaching_publisher = self.create_publisher(String, topics.TEACHING, qos.STATUS)
        self.create_subscription(String, topics.TEACH, self.on_teach, qos.COMMAND_QUEUE)
        self.create_subscription(JointState, topics.JOINT_STATES, self.on_joint_states, qos.SENSOR_SUBSCRIBER)
        self.create_subscription(Float32MultiArray, topics.FEATURES, self.on_features, qos.LATEST)
        self.create_subscription(String, topics.STATUS, self.on_status, qos.STATUS)
        # The latest one counts (transient local: one published before this node started too).
        self.trajectory: JointTrajectory | None = None
        self.create_subscription(JointTrajectory, topics.TEACH_TRAJECTORY, self.on_trajectory, qos.LATEST)
        self.create_timer(TICK_S, self.on_tick)
        self.planner = Planner(self.model)
        self.warm = threading.Thread(target=self.warm_up, daemon=True)
        self.warm.start()
        self.get_logger().info(f'teaching {self.checkpoint} (taught so far: '
                               f'{", ".join(lesson.taught_words(self.checkpoint)) or "none"})')

    def warm_up(self) -> None:
        """What every lesson needs, loaded while the robot idles (torch and the trainer, the
        robot's kinematics, home): a first lesson measured 55 s from request to its first step
        without it."""
        try:
            from grounding_lab import checkpoint, patterns, trainer  # noqa: F401  (torch with them)
            from icub_sim.lexicon import parse_lexicon
            self.planner.warm(parse_lexicon(self.current_dataset()['lexicon'], '<running lexicon>'))
        except Exception as err:  # noqa: BLE001 - a lesson would meet the same error and say it
            self.get_logger().warning(f'warming up for lessons: {type(err).__name__}: {err}')

    # --- inputs ------------------------------------------------------------------------
    def on_joint_states(self, msg: JointState) -> None:
        index = {name: i for i, name in enumerate(msg.name)}
        if all(name in index for name in ARM_JOINTS):
            self.joints = np.array([msg.position[index[name]] for name in ARM_JOINTS])
            self.joints_at = self._now()

    def on_features(self, msg: Float32MultiArray) -> None:
        self.features, self.features_at = np.asarray(msg.data, float), self._now()

    def on_trajectory(self, msg: JointTrajectory) -> None:
        self.trajectory = msg

    def on_status(self, msg: String) -> None:
        try:
            status = json.loads(msg.data)
        except json.JSONDecodeError:
            return
        if status.get('state') == 'model' and self.awaited_model and status.get('model') == self.awaited_model[0]:
            # From the request heard to the grounding node running the new model.
            self.publish(**self.awaited_model[1], lesson_s=round(time.monotonic() - self.lesson_started, 1))
            self.awaited_model, self.lesson = None, None
        elif status.get('command'):
            self.command_state = status.get('state')

    def on_teach(self, msg: String) -> None:
        try:
            request = parse_request(msg.data)
        except TeachError as err:
            return self.refuse(None, str(err))
        word = 'undo' if isinstance(request, UndoRequest) else request.word
        if self.lesson is not None:
            return self.refuse(word, f'a lesson is in progress ({self.lesson}): one at a time', busy=True)
        if self.command_state in BUSY_STATES:
            return self.refuse(word, 'the robot is carrying out a command: teach when it is done')
        self.lesson, self.lesson_started = word, time.monotonic()
        self.start(self.undo if isinstance(request, UndoRequest) else lambda: self.prepare(request))

    # --- the lesson, step by step ------------------------------------------------------
    def start(self, work) -> None:
        threading.Thread(target=self.guarded, args=(work,), daemon=True).start()

    def guarded(self, work) -> None:
        try:
            work()
        except TeachError as err:
            self.refuse(self.lesson, str(err))
        except Exception as err:  # noqa: BLE001 - a lesson's failure must not take the node down
            self.get_logger().error(f'lesson {self.lesson} failed: {type(err).__name__}: {err}')
            self.publish(state='failed', word=self.lesson, reason=f'{type(err).__name__}: {err}')
            self.lesson = None

    def prepare(self, request: TeachRequest) -> None:
        from grounding_lab.checkpoint import read
        dataset = self.current_dataset()
        request = check_words(request, dataset['lexicon'])
        blob = read(self.checkpoint)
        lesson.check_grows(blob)    # before the arm moves: a lesson that cannot be learned changes nothing
        self.warm.join()
        lower, upper = blob['normalisation']['lower'], blob['normalisation']['upper']
        if request.trajectory:
            shown = self.trajectory
            if shown is None:
                raise TeachError(f'no trajectory on {self.resolve_topic_name(topics.TEACH_TRAJECTORY)}: publish the '
                                 'demonstration there first (trajectory_msgs/JointTrajectory)')
            times = [p.time_from_start.sec + p.time_from_start.nanosec * 1e-9 for p in shown.points]
            demo_plan = self.planner.from_trajectory(request, dataset['lexicon'], shown.joint_names, times,
                                                     [list(p.positions) for p in shown.points], lower, upper)
        else:
            demo_plan = self.planner.plan(request, dataset['lexicon'], lower, upper)
        self.pending = (dataset, blob)
        self.publish(state='demonstrating', word=request.word, command=request.command,
                     abstract=request.abstract, step=0, steps=len(demo_plan.setpoints))
        self.demo = Demonstration(demo_plan, np.asarray(dataset['features'][request.tool], float), self.times)

    def on_tick(self) -> None:
        if self.awaited_model and time.monotonic() > self.awaited_model[2]:
            self.refuse(self.lesson, f'the grounding node did not load the new model within {SWAP_WAIT_S:g} s '
                        '(its log says why); the files are in place for its next start', state='failed')
            self.awaited_model = None
        if self.demo is None:
            return
        demo = self.demo
        try:
            if self.command_state in BUSY_STATES:   # two writers of the arm: the recording is not the lesson
                raise TeachError('a command started during the demonstration: teach again when it is done')
            effect = demo.tick(self._now(), self.joints, self.joints_at, self.features, self.features_at)
        except TeachError as err:
            self.demo = None
            return self.refuse(self.lesson, str(err))
        if effect is None:
            return
        kind, value = effect
        if kind == 'setpoint':
            self.publish_setpoint(value)
            if demo.step > 0:
                self.publish(state='demonstrating', word=self.lesson, step=demo.step, steps=len(demo.plan.setpoints))
        else:
            self.demo = None
            self.publish_setpoint(demo.plan.home)
            dataset, blob = self.pending
            self.start(lambda: self.learn(demo.plan, value, dataset, blob))

    def learn(self, demo_plan, recorded, dataset, blob) -> None:
        word = demo_plan.request.word
        grown = lesson.grown_dataset(dataset, demo_plan, recorded)
        last = [0.0]

        def progress(epochs, max_epochs, eta_s, mse):
            if time.monotonic() - last[0] >= 0.5:   # a few lines a second, not one per chunk
                last[0] = time.monotonic()
                self.publish(state='learning', word=word, epochs=epochs, max_epochs=max_epochs, eta_s=round(eta_s, 1),
                             mse=mse)
        learned = lesson.learn(blob, grown, word, self.seed, progress)
        lesson.install(self.checkpoint, learned, grown)
        self.await_model(model_id(self.checkpoint), dict(
            state='taught', word=word, command=demo_plan.request.command, abstract=demo_plan.request.abstract,
            epochs=learned.epochs, converged=learned.converged, mse=learned.mse, learn_s=round(learned.seconds, 1),
            commands_right=learned.right, commands_checked=learned.of))

    def undo(self) -> None:
        lesson.undo(self.checkpoint)
        self.await_model(model_id(self.checkpoint), dict(state='undone', word='undo',
                                                         taught=lesson.taught_words(self.checkpoint)))

    def await_model(self, model: str, status: dict) -> None:
        status['model'] = model
        self.awaited_model = (model, status, time.monotonic() + SWAP_WAIT_S)

    def current_dataset(self) -> dict:
        from grounding_lab.data import DatasetError, load_dataset
        path = lesson.carried(self.checkpoint)
        try:
            return load_dataset(path if path.exists() else self.base_dataset)
        except DatasetError as err:
            raise TeachError(str(err)) from None

    # --- out ---------------------------------------------------------------------------
    def refuse(self, word, reason: str, state: str = 'refused', busy: bool = False) -> None:
        """A request that changed nothing (or, state 'failed', a lesson that did not finish)."""
        self.get_logger().warning(f'{state}{f" {word}" if word else ""}: {reason}')
        self.publish(state=state, word=word, reason=reason)
        if not busy:   # a request refused for a lesson in progress leaves that lesson running
            self.lesson = None

    def publish(self, **fields) -> None:
        self.teaching_publisher.publish(String(data=json.dumps({**fields, 'stamp': self._now()})))

    def publish_setpoint(self, positions) -> None:
        msg = JointState()
        msg.header.stamp = self.get_clock().now().to_msg()
        msg.name = list(ARM_JOINTS)
        msg.position = [float(v) for v in positions]
        self.arm_publisher.publish(msg)

    def _now(self) -> float:
        return self.get_clock().now().nanoseconds * 1e-9


main = main_for(WordTeacher, 'word_teacher')
