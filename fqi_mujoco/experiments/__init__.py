"""Experiments built from the layers below: the paper's setup and its reproduction."""
