"""Results against ground truth: recognition, actions, positions and activities."""
