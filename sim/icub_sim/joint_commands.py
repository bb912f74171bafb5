"""The rule every robot driver of the graph applies to a joint command before a motor sees it.

One rule for the simulated bridge (icub_bridge) and the real robot's adapter
(icub_real_adapter): names known and each given once, positions finite, as many positions as
names, and every target inside the URDF's limits (a target outside is clamped, and said). A
rejected command raises RobotCommandError with a sentence naming the problem. The limits come
from the icub-models URDF itself (urdf_limits), so a driver without PyBullet has the same ones.
"""
from __future__ import annotations

import math
import xml.etree.ElementTree as ElementTree
from dataclasses import dataclass, field


class RobotCommandError(ValueError):
    """A command the robot will not execute; the text says why."""


@dataclass(frozen=True)
class JointCommand:
    targets: dict[str, float]
    warnings: tuple[str, ...] = field(default_factory=tuple)


def validate_joint_command(names, positions, limits: dict[str, tuple[float, float]],
                           group: str) -> JointCommand:
    """Targets by name for the joints of `group` (whose limits are given), clamped into them."""
    if not names:
        raise RobotCommandError(f'{group} command is empty')
    if len(names) != len(positions):
        raise RobotCommandError(f'{group} command has {len(names)} names but {len(positions)} positions')
    unknown = [n for n in names if n not in limits]
    if unknown:
        raise RobotCommandError(f'{group} command names unknown joint(s) {", ".join(map(repr, unknown))}; '
                                f'{group} joints are {", ".join(limits)}')
    repeated = sorted({n for n in names if list(names).count(n) > 1})
    if repeated:
        raise RobotCommandError(f'{group} command names joint(s) more than once: {", ".join(repeated)}')
    bad = [f'{n}={p}' for n, p in zip(names, positions) if not math.isfinite(p)]
    if bad:
        raise RobotCommandError(f'{group} command has non-finite position(s): {", ".join(bad)}')
    targets, warnings = {}, []
    for name, position in zip(names, positions):
        lower, upper = limits[name]
        clamped = min(max(position, lower), upper)
        if clamped != position:
            warnings.append(f'{name}: {position:.4f} rad is outside [{lower:.4f}, {upper:.4f}], '
                            f'clamped to {clamped:.4f}')
        targets[name] = clamped
    return JointCommand(targets, tuple(warnings))


def urdf_limits(model: str, names) -> dict[str, tuple[float, float]]:
    """{joint: (lower, upper)} in rad for `names`, read from the icub-models URDF of `model`
    (what PyBullet reads too). KeyError naming the joints the URDF lacks or leaves unlimited."""
    import icub_models
    root = ElementTree.parse(str(icub_models.get_model_file(model))).getroot()
    found = {}
    for joint in root.iter('joint'):
        limit = joint.find('limit')
        if limit is not None and 'lower' in limit.attrib and 'upper' in limit.attrib:
            found[joint.get('name')] = (float(limit.get('lower')), float(limit.get('upper')))
    missing = [n for n in names if n not in found]
    if missing:
        raise KeyError(f'the {model} URDF has no limits for {", ".join(missing)}')
    return {n: found[n] for n in names}
