"""Running grids of independent cells, locally or on Ray (`cells`), and Ray's model build
(`ray_engine`)."""
