"""The wiring and running of a scenario: its config (scenario), the Diagram (builder), the
simulation and its metrics, pushes, model error, delays, and the paper's experiments."""
