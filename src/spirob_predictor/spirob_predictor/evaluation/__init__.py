"""Evaluation of probabilistic forecasters: the paper's metrics (Table I), protocol, figures and tables."""
