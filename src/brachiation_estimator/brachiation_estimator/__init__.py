"""brachiation_estimator package."""
