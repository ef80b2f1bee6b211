"""Edit propagation with deep features, DeepProp (thesis chapter 6), and its baselines."""
