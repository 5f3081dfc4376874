"""The study pipeline: the one place that reads params.yaml and wires sim, rewards and SB3."""
