"""dem_mini (under construction)."""
