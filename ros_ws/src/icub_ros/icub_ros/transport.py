"""The graph's DDS transport profile: shared memory with room for camera frames.

Fast DDS's shared-memory transport gives each participant one 512 KiB segment for every
message it sends. A 320x240 camera frame takes 230 KB of it, so two fit. After a reader of the
same participant's joint states is killed (SIGKILL, as the supervision tests and a crash do),
the frames can stop reaching every reader for seconds while the joint states still flow: the
detector falls silent (measured: docs/architecture.md). Most likely, from Fast DDS's source:
buffers the dead reader was sent stay referenced, scattered through the segment, and Fast DDS
frees buffers only until the *total* free space is enough, so the segment is left with room in
bytes and none in one piece a frame fits in. An 8 MiB segment (config/fastdds.xml) holds thirty
frames, and with it the stall was not seen again.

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
