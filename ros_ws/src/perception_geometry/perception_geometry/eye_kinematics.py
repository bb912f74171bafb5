"""Where the eye is, from the robot's own joint angles (its proprioception, not the tool).

The detector needs the eye pose to map pixels onto the table. It comes from the real iCub
URDF in a kinematics-only PyBullet client of its own (no physics stepping, no rendering),
and the head camera model of icub_sim, the same one that draws the frames.
"""
from __future__ import annotations

from icub_sim.camera import HeadCamera
from icub_sim.quiet import direct_client
from icub_sim.robot import DEFAULT_MODEL, HEAD_LINK, ICubRobot
from perception_geometry.table_geometry import EyePose


class EyeKinematics:
    def __init__(self, client, robot: ICubRobot, camera: HeadCamera):
        self.client = client
        self.robot = robot
        self.camera = camera

    @classmethod
    def load(cls, model: str = DEFAULT_MODEL) -> 'EyeKinematics':
        client = direct_client()
        return cls(client, ICubRobot.load(client, model), HeadCamera())

    def eye_pose(self, joint_angles: dict[str, float]) -> EyePose:
        """The eye pose for these joints (any subset; unknown names ignored, others at 0)."""
        for name, value in joint_angles.items():
            joint = self.robot.joints.get(name)
            if joint is not None:
                self.client.resetJointState(self.robot.body_id, joint.index, float(value))
        return EyePose.from_gaze(*self.camera.pose(*self.robot.link_pose(HEAD_LINK)))

    def close(self) -> None:
        self.client.disconnect()
