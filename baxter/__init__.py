"""Baxter: robot model, inverse kinematics, ruckig-timed fold trajectories and their execution
in PyBullet (default) or on a real robot over ROS 2 (sections III-B and III-C of the paper)."""
