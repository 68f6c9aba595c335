"""The closed loop: sampling, plant integration, stop rules and results."""
