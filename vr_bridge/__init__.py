"""VR bridge: the headset (a Unity app) connects over TCP the way Unity's ROS-TCP-Connector does.

Modules: :mod:`~vr_bridge.protocol` (the ROS-TCP-Endpoint 0.7 frames);
:mod:`~vr_bridge.headset_interface` (one import for the interface: the table in
:mod:`~vr_bridge.interface_table`, messages and CDR in :mod:`~vr_bridge.cdr`, the codecs
:mod:`~vr_bridge.decision_codec` and :mod:`~vr_bridge.update_codec`, :mod:`~vr_bridge.markers`,
:mod:`~vr_bridge.jpeg`); the locked-down TCP server :mod:`~vr_bridge.server` with its
configuration (:mod:`~vr_bridge.server_config`), per-connection flow control
(:mod:`~vr_bridge.connection`), authentication (:mod:`~vr_bridge.auth`), registrations
(:mod:`~vr_bridge.registry`) and service broker (:mod:`~vr_bridge.service_broker`);
:mod:`~vr_bridge.embedded` (the tree's channel inside the engine, ``open_headset_channel``),
:mod:`~vr_bridge.relay` and :mod:`~vr_bridge.ros_channel` (relay mode over ROS 2),
:mod:`~vr_bridge.headset_sim` (a simulated headset). The contract for app developers is
``docs/headset_interface.md``.
"""
