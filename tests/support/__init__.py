"""Test support shared by the test modules: reference twins, problems, ODE, CLI helpers."""
