"""QoS profiles of the dftc_ros topics."""

from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy

#: odom, force_setpoint, reference, certificate: every sample matters to the lockstep loop.
#: The depth lets a recorder lag up to 100 samples behind the loop without losing one.
CONTROL = QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=100,
                     reliability=ReliabilityPolicy.RELIABLE,
                     durability=DurabilityPolicy.VOLATILE)

#: /clock as published by the plant; reliable, so it also serves best-effort subscribers.
CLOCK = QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=10,
                   reliability=ReliabilityPolicy.RELIABLE)

#: /diagnostics, as diagnostic_updater publishes it.
DIAGNOSTICS = QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=10,
                         reliability=ReliabilityPolicy.RELIABLE)

#: What a recorder subscribes with: reliable and deep, so it keeps up with a burst.
RECORDER = QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=1000,
                      reliability=ReliabilityPolicy.RELIABLE,
                      durability=DurabilityPolicy.VOLATILE)
