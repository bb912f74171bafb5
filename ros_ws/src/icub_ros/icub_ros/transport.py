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

Only under the LOCALHOST discovery range, the graph's default: there rmw_fastrtps puts shared
memory in every participant whatever the user's transport settings say, and the profile only
gives it room. Under any other range the user's choice of transports stands (the two-host test
picks UDP alone with FASTDDS_BUILTIN_TRANSPORTS), so the profile is not added there, and a
process that inherited it (scripts/env.sh) and left LOCALHOST drops it.

Pure: the choice of profile is made on an environment mapping, before rclpy.init.
"""
from __future__ import annotations

import os
from collections.abc import MutableMapping

from .paths import share_file

PROFILE_VARIABLE = 'FASTRTPS_DEFAULT_PROFILES_FILE'
RANGE_VARIABLE = 'ROS_AUTOMATIC_DISCOVERY_RANGE'
PROFILE = 'config/fastdds.xml'


def graph_profile() -> str:
    return str(share_file('icub_ros', PROFILE))


def use_graph_profile(environ: MutableMapping[str, str] = os.environ) -> str:
    """Point Fast DDS at the graph's profile under LOCALHOST discovery unless the user named a
    profile (even an empty name: that is a choice too); off LOCALHOST, no graph profile. Returns
    the profile in force, '' for none."""
    ours = graph_profile()
    local = environ.get(RANGE_VARIABLE, '').strip().upper() == 'LOCALHOST'
    if local and PROFILE_VARIABLE not in environ:
        environ[PROFILE_VARIABLE] = ours
    elif not local and environ.get(PROFILE_VARIABLE) == ours:
        del environ[PROFILE_VARIABLE]
    return environ.get(PROFILE_VARIABLE, '')
