"""Tools built from the primitives the lexicon lists, lying on the table."""
from __future__ import annotations

import pybullet

from .lexicon import Tool

SMALL_TOOL_MASS = 0.05
BIG_TOOL_MASS = 0.2


def build_tool(client, tool: Tool, position, yaw: float) -> int:
    """Create one rigid body for `tool`; `position` is the bottom centre (x, y, z)."""
    kinds, half_extents, radii, lengths, frames = [], [], [], [], []
    for part in tool.parts:
        if part.kind == 'box':
            kinds.append(pybullet.GEOM_BOX)
            half_extents.append([d / 2 for d in part.dims])
            radii.append(0.0)
            lengths.append(0.0)
        else:
            kinds.append(pybullet.GEOM_CYLINDER)
            half_extents.append([0.0, 0.0, 0.0])
            radii.append(part.dims[0])
            lengths.append(part.dims[1])
        frames.append([part.at[0], part.at[1], part.height / 2])
    colour = list(tool.rgb) + [1.0]
    visual = client.createVisualShapeArray(
        shapeTypes=kinds, halfExtents=half_extents, radii=radii, lengths=lengths,
        visualFramePositions=frames)
    collision = client.createCollisionShapeArray(
        shapeTypes=kinds, halfExtents=half_extents, radii=radii, lengths=lengths,
        collisionFramePositions=frames)
    mass = BIG_TOOL_MASS if tool.is_big else SMALL_TOOL_MASS
    body = client.createMultiBody(
        baseMass=mass, baseCollisionShapeIndex=collision, baseVisualShapeIndex=visual,
        basePosition=list(position), baseOrientation=client.getQuaternionFromEuler([0, 0, yaw]))
    client.changeVisualShape(body, -1, rgbaColor=colour)  # the array API takes no colours
    return body
