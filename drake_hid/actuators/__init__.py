"""Plant-side actuation: the hydraulic actuators and their force loops, the gain tuning, and
the single-joint torque bench."""
