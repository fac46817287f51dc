"""rins.link."""
