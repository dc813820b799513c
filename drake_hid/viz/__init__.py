"""Meshcat overlays and hosting, recorded replays, and plots."""
