"""circumnav."""
