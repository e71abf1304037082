"""fem_reference (under construction)."""
