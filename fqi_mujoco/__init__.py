"""fqi-mujoco: fuzzy Q-iteration (Busoniu et al., FUZZ-IEEE 2007) on MuJoCo and dm_control."""

__version__ = "0.1.0"
