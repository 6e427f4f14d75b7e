"""VR bridge: the headset (a Unity app) connects over TCP the way Unity's ROS-TCP-Connector does."""
