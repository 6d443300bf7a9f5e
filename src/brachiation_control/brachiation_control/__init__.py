"""brachiation_control package."""
