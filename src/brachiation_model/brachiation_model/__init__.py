"""brachiation_model package."""
