"""The simulated world: one PyBullet client holding the iCub, a table and at most one tool.

World.create() builds it headless (DIRECT). Physics runs at 240 Hz; the robot's joints follow
minimum-jerk set-points. A World can also be a render-only replica (physics=False) that
copies another world's snapshot, so a second process can draw frames while the first keeps
the physics in real time.
"""
from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
import pybullet

from . import egl
from .camera import HeadCamera
from .lexicon import Lexicon, load_lexicon
from .quiet import direct_client
from .robot import DEFAULT_MODEL, HAND_DH_XYZ, HAND_LINK, HEAD_LINK, ICubRobot
from .tools import build_tool

TIME_STEP = 1.0 / 240.0
GRAVITY = -9.81
# The table: its top 12 cm below the waist, its near edge 14 cm in front of it.
TABLE_TOP_Z = -0.12
TABLE_CENTRE_XY = (-0.33, 0.05)
TABLE_HALF_EXTENTS = (0.19, 0.35, 0.02)
TABLE_RGBA = (0.80, 0.76, 0.68, 1.0)
# Where tools go when no position is given, and the area the hand reaches and the eye sees.
DEFAULT_TOOL_XY = (-0.31, 0.06)
PLACEMENT_X = (-0.36, -0.26)
PLACEMENT_Y = (-0.02, 0.14)
DROP_CLEARANCE = 0.002
BASE_POS, BASE_ORN = 0, 1
# The merged model has no finger joints, so a fixed constraint stands in for the
# preprogrammed grasps (paper Sect. 4.2.2): the power grasp holds a big tool's centre in the
# palm (the hand's DH frame), the precision grasp a small tool at the fingertips, a few
# centimetres further out along the wrist-to-palm direction.
PRECISION_REACH = 0.035
GRIPS = ('power', 'precision')
CONSTRAINT_FORCE = 200.0


@dataclass
class Snapshot:
    """What a renderer needs to draw the world as it is now."""
    joint_positions: dict[str, float]
    tool: str | None = None
    tool_pose: tuple = field(default_factory=tuple)


class World:
    def __init__(self, client, robot: ICubRobot, table_id: int, camera: HeadCamera,
                 lexicon: Lexicon, physics: bool):
        self.client = client
        self.robot = robot
        self.table_id = table_id
        self.camera = camera
        self.lexicon = lexicon
        self.physics = physics
        self.time = 0.0
        self.tool_name: str | None = None
        self.tool_id: int | None = None
        self.grasp: tuple[str, int, tuple] | None = None  # (grip, constraint id, table pose)

    @classmethod
    def create(cls, lexicon: Lexicon | None = None, model: str = DEFAULT_MODEL,
               physics: bool = True, renderer: str = 'tiny') -> 'World':
        """renderer: 'tiny' or 'egl' (camera.RENDERERS); egl.RendererUnavailable if egl cannot run."""
        camera = HeadCamera(renderer=renderer)
        client = direct_client()
        if renderer == 'egl':
            try:  # before any body: the plugin draws only what is created after it
                egl.load(client)
            except Exception:
                client.disconnect()
                raise
        client.setTimeStep(TIME_STEP)
        client.setGravity(0, 0, GRAVITY if physics else 0.0)
        robot = ICubRobot.load(client, model)
        table = _build_table(client)
        _let_robot_pass_table(client, robot, table)
        world = cls(client, robot, table, camera, lexicon or load_lexicon(), physics)
        robot.reset({name: 0.0 for name in robot.joint_names})
        return world

    # --- tools --------------------------------------------------------------------------
    def place_tool(self, name: str, x: float | None = None, y: float | None = None,
                   yaw: float = 0.0) -> int:
        """Put the named tool on the table (replacing any other). KeyError if unknown."""
        tool = self.lexicon.tool(name)
        x = DEFAULT_TOOL_XY[0] if x is None else x
        y = DEFAULT_TOOL_XY[1] if y is None else y
        if not self.on_table(x, y):
            raise ValueError(f'position ({x:.3f}, {y:.3f}) is off the table')
        self.clear_tool()
        self.tool_id = build_tool(self.client, tool, (x, y, TABLE_TOP_Z + DROP_CLEARANCE), yaw)
        self.tool_name = tool.name
        return self.tool_id

    def clear_tool(self) -> None:
        self.release_tool(put_back=False)
        if self.tool_id is not None:
            self.client.removeBody(self.tool_id)
        self.tool_id = None
        self.tool_name = None

    def grasp_tool(self, grip: str) -> None:
        """Take the tool on the table into the right hand with a power or precision grip."""
        if grip not in GRIPS:
            raise ValueError(f'unknown grip {grip!r}; grips are {", ".join(GRIPS)}')
        if self.tool_id is None:
            raise ValueError('no tool on the table to grasp')
        if self.grasp is not None:
            raise ValueError(f'already holding {self.tool_name} ({self.grasp[0]} grip)')
        table_pose = self.client.getBasePositionAndOrientation(self.tool_id)
        tool = self.lexicon.tool(self.tool_name)
        centre = (0.0, 0.0, max(part.height for part in tool.parts) / 2)
        hold = _grip_point(grip)
        hand_pos, hand_orn = self.robot.link_pose(HAND_LINK)
        # Teleport first so the constraint starts satisfied instead of yanking the tool.
        pos, orn = self.client.multiplyTransforms(hand_pos, hand_orn, hold, (0, 0, 0, 1))
        pos, _ = self.client.multiplyTransforms(pos, orn, [-c for c in centre], (0, 0, 0, 1))
        self.client.resetBasePositionAndOrientation(self.tool_id, pos, orn)
        for link in [-1, *self.robot.links.values()]:
            self.client.setCollisionFilterPair(self.robot.body_id, self.tool_id, link, -1, enableCollision=0)
        constraint = self.client.createConstraint(
            self.robot.body_id, self.robot.links[HAND_LINK], self.tool_id, -1, pybullet.JOINT_FIXED,
            (0, 0, 0), hold, centre)
        self.client.changeConstraint(constraint, maxForce=CONSTRAINT_FORCE)
        self.grasp = (grip, constraint, table_pose)

    def release_tool(self, put_back: bool = True) -> bool:
        """Let go of a held tool and put it back where it lay; False if nothing was held."""
        if self.grasp is None:
            return False
        _grip, constraint, table_pose = self.grasp
        self.client.removeConstraint(constraint)
        self.grasp = None
        if put_back and self.tool_id is not None:
            self.client.resetBasePositionAndOrientation(self.tool_id, *table_pose)
            self.client.resetBaseVelocity(self.tool_id, (0, 0, 0), (0, 0, 0))
        return True

    @staticmethod
    def on_table(x: float, y: float) -> bool:
        return (abs(x - TABLE_CENTRE_XY[0]) < TABLE_HALF_EXTENTS[0]
                and abs(y - TABLE_CENTRE_XY[1]) < TABLE_HALF_EXTENTS[1])

    def tool_pose(self):
        if self.tool_id is None:
            return None
        state = self.client.getBasePositionAndOrientation(self.tool_id)
        return np.array(state[BASE_POS]), np.array(state[BASE_ORN])

    # --- time ---------------------------------------------------------------------------
    def step(self, count: int = 1) -> None:
        for _ in range(count):
            self.robot.apply_motors(self.time)
            self.client.stepSimulation()
            self.time += TIME_STEP

    def run_for(self, seconds: float) -> None:
        self.step(int(round(seconds / TIME_STEP)))

    # --- seeing -------------------------------------------------------------------------
    def render(self) -> np.ndarray:
        return self.camera.render(self.client, *self.robot.link_pose(HEAD_LINK))

    def snapshot(self) -> Snapshot:
        positions = dict(zip(self.robot.joint_names, self.robot.positions().tolist()))
        pose = self.tool_pose()
        return Snapshot(positions, self.tool_name,
                        () if pose is None else (tuple(pose[0]), tuple(pose[1])))

    def apply_snapshot(self, snapshot: Snapshot) -> None:
        """Make this (render-only) world look like the snapshot's."""
        for name, value in snapshot.joint_positions.items():
            self.client.resetJointState(self.robot.body_id, self.robot.joints[name].index, value)
        if snapshot.tool != self.tool_name:
            self.clear_tool()
            if snapshot.tool is not None:
                self.place_tool(snapshot.tool)
        if self.tool_id is not None and snapshot.tool_pose:
            self.client.resetBasePositionAndOrientation(self.tool_id, *snapshot.tool_pose)

    def close(self) -> None:
        if self.camera.renderer == 'egl':
            from .robot import quiet_stdio
            with quiet_stdio():  # the plugin says goodbye on stdout
                self.client.disconnect()
        else:
            self.client.disconnect()


def _grip_point(grip: str) -> tuple[float, float, float]:
    """Where the grip holds the tool's centre, in the r_hand link frame."""
    palm = np.array(HAND_DH_XYZ)
    if grip == 'power':
        return tuple(palm)
    return tuple(palm + PRECISION_REACH * palm / np.linalg.norm(palm))


def _let_robot_pass_table(client, robot: ICubRobot, table: int) -> None:
    # The arm's recorded paths stay above the table, but swinging up from the zero pose
    # would sweep the forearm through its edge; the table is a prop, not an obstacle.
    for link in [-1, *robot.links.values()]:
        client.setCollisionFilterPair(robot.body_id, table, link, -1, enableCollision=0)


def _build_table(client) -> int:
    centre = (*TABLE_CENTRE_XY, TABLE_TOP_Z - TABLE_HALF_EXTENTS[2])
    collision = client.createCollisionShape(pybullet.GEOM_BOX, halfExtents=TABLE_HALF_EXTENTS)
    visual = client.createVisualShape(pybullet.GEOM_BOX, halfExtents=TABLE_HALF_EXTENTS,
                                      rgbaColor=TABLE_RGBA)
    return client.createMultiBody(0.0, collision, visual, basePosition=centre)
