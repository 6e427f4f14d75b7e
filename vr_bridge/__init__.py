"""VR bridge: the headset (a Unity app) connects over TCP the way Unity's ROS-TCP-Connector does.

Modules: :mod:`~vr_bridge.protocol` (the ROS-TCP-Endpoint 0.7 frames),
:mod:`~vr_bridge.headset_interface` (the topic/service table and conversions),
:mod:`~vr_bridge.server` (the locked-down TCP server), :mod:`~vr_bridge.embedded` (the tree's
channel inside the engine, ``open_headset_channel``), :mod:`~vr_bridge.relay` and
:mod:`~vr_bridge.ros_channel` (relay mode over ROS 2), :mod:`~vr_bridge.headset_sim` (a
simulated headset). The contract for app developers is ``docs/headset_interface.md``.
"""
