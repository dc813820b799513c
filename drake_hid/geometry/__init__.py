"""Geometry below every layer: contact-surface frames, orientations, support polygons."""
