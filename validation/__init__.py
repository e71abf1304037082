"""validation (under construction)."""
