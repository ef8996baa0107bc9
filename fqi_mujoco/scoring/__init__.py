"""Scoring a controller by a problem's protocol, the one way every study scores one
(`score`: the runs, the statistics, the real-time modes); the studies build on it."""
