"""
QoS profiles, defined once for every node.

Sensor streams (odometry, clouds, scans, pressure) are best effort: a late sample is
worth less than the next one.  ``medium`` is latched state: reliable, transient local,
depth 1, so a node that starts (or restarts) late still receives the current medium.
Commands, goals and plans are reliable.
"""

from rclpy.qos import (DurabilityPolicy, HistoryPolicy, qos_profile_sensor_data, QoSProfile,
                       ReliabilityPolicy)

SENSOR = qos_profile_sensor_data

LATCHED = QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=1,
                     reliability=ReliabilityPolicy.RELIABLE,
                     durability=DurabilityPolicy.TRANSIENT_LOCAL)

COMMAND = QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=10,
                     reliability=ReliabilityPolicy.RELIABLE,
                     durability=DurabilityPolicy.VOLATILE)
