"""rins.analysis."""
