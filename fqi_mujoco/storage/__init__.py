"""Files on disk: atomic writes, JSON, saved models, provenance and results directories."""
