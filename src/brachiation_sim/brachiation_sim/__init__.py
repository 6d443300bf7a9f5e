"""brachiation_sim package."""
