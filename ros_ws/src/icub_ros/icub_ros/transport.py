"""The graph's DDS transport profile: shared memory with room for camera frames.

Fast DDS's shared-memory transport gives each participant one 512 KiB segment for every
message it sends. A 320x240 camera frame takes 230 KB of it, so two fit. When a reader of the
same participant's small messages is killed (SIGKILL, as the supervision tests and a crash
do), buffers it held stay referenced, scattered through the segment; Fast DDS frees buffers
only until the *total* free space is enough, so the segment can be left with room in bytes
but no piece a frame fits in. Then every frame fails to be sent, through shared memory, to
every reader, for as long as that lasts, while the joint states still fit and flow: the
detector falls silent. docs/architecture.md has the measurements. An 8 MiB segment
(config/fastdds.xml) holds thirty frames: a few stuck buffers cannot split it so.

Pure: the choice of profile is made on an environment mapping, before rclpy.init.
"""
from __future__ import annotations

import os
from collections.abc import MutableMapping

from .paths import share_file

PROFILE_VARIABLE = 'FASTRTPS_DEFAULT_PROFILES_FILE'
PROFILE = 'config/fastdds.xml'


def use_graph_profile(environ: MutableMapping[str, str] = os.environ) -> str:
    """Point Fast DDS at the graph's profile unless the user named one (even an empty one:
    that is a choice too); the profile in force, '' for none."""
    if PROFILE_VARIABLE not in environ:
        environ[PROFILE_VARIABLE] = str(share_file('icub_ros', PROFILE))
    return environ[PROFILE_VARIABLE]
