"""Training: losses, the two-stage trainer, data parallelism, the spirob-train CLI."""
