"""Simulator node (written in issue 3)."""
