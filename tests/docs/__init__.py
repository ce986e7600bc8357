"""The repository's documents and the gallery."""
