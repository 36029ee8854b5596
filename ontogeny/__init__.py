"""ontogeny."""
