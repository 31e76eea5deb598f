"""Analysis tools for tisph: exact reference solutions and error metrics (pure NumPy)."""
