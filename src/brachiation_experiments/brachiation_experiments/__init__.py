"""Closed-loop experiments of the brachiation suite."""
