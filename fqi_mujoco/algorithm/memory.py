"""Up-front memory estimates, so that a request too large for this machine is refused in
one line before it allocates, instead of swapping or being killed part-way through."""

import os

from fqi_mujoco.errors import ValidationError

__all__: list[str] = []  # Internal to the package: its public face is fqi_mujoco.__all__.


def available_bytes() -> int:
  """Memory this process can still allocate: MemAvailable, else the physical memory."""
  try:
    with open("/proc/meminfo") as f:
      for line in f:
        if line.startswith("MemAvailable:"):
          return int(line.split()[1]) * 1024
  except OSError:
    pass
  return os.sysconf("SC_PAGE_SIZE") * os.sysconf("SC_PHYS_PAGES")


def model_bytes(n_sets: int, n_actions: int, n_dims: int, *, layout: str = "csr") -> int:
  """Bytes a built model and its solve need, at most.

  Per transition, "csr": its reward and next state (8 + 8 D), its CSR row pointer (8) and
  at most 2**D memberships (int32 index + float64 degree); "factored": its reward and D
  (int32 lower core, float64 upper degree) pairs (8 + 12 D). Per set and action, two
  float64 thetas (the parallel sweep writes into a second array).
  """
  transitions = n_sets * n_actions
  if layout == "factored":
    per_transition = 8 + 12 * n_dims
  else:
    per_transition = 8 + 8 * n_dims + 8 + 12 * 2**n_dims
  return transitions * per_transition + 2 * 8 * transitions


def check_fits(n_bytes: int, *, what: str, advice: str) -> None:
  """Raises ValidationError unless n_bytes fits in memory.

  Args:
    n_bytes: the estimate.
    what: what needs it ("a model of 7,056 sets x 9 actions").
    advice: what the caller can change to make it fit ("use fewer cores or actions").
  """
  free = available_bytes()
  if n_bytes > free:
    raise ValidationError(
      f"{what} needs about {n_bytes / 2**30:,.1f} GiB of memory, but "
      f"only {free / 2**30:,.1f} GiB is available; {advice}"
    )
