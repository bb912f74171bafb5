"""The QoS profiles of the graph, REP-2003 style, declared once.

Drivers publish their sensor streams reliable (the system default), so that reliable and
best-effort subscribers can both connect; subscribers of sensor streams use the sensor-data
profile (best effort, shallow), so a slow reader never holds the driver back.
"""
from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy, qos_profile_sensor_data

# Publisher side of a sensor stream (joint states, camera, segmentation, target).
SENSOR_PUBLISHER = QoSProfile(depth=10, reliability=ReliabilityPolicy.RELIABLE,
                              history=HistoryPolicy.KEEP_LAST)
# Subscriber side of a sensor stream.
SENSOR_SUBSCRIBER = qos_profile_sensor_data
# Commands and words: every message matters, none is replayed to a late joiner.
COMMAND = QoSProfile(depth=10, reliability=ReliabilityPolicy.RELIABLE)
# The latest value only, also for a late joiner (the detector's features).
LATEST = QoSProfile(depth=1, reliability=ReliabilityPolicy.RELIABLE,
                    durability=DurabilityPolicy.TRANSIENT_LOCAL)
# Status streams: the recent history, replayed to a late joiner.
STATUS = QoSProfile(depth=10, reliability=ReliabilityPolicy.RELIABLE,
                    durability=DurabilityPolicy.TRANSIENT_LOCAL)
