"""History-conditioned, physics-informed flow-matching predictor of SpiRob motion, its baselines, training, evaluation and nodes."""
