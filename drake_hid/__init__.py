"""drake-hid: hierarchical inverse dynamics for torque-controlled humanoids, as Drake systems."""
