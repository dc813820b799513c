"""The robot model: where it lives and how it enters a MultibodyPlant (model, description,
meshes, stance), the per-tick dynamics quantities the controller reads, and the planar model
the capture planner uses."""
