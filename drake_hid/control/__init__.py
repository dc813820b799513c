"""The controllers (hierarchical and orthogonal-decomposition inverse dynamics), the hierarchy
they are configured by, their references, the capture planner and the fault monitor."""
