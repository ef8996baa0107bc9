"""Set-up every test process shares."""


def pytest_configure(config):
  # On its first import in a fresh environment matplotlib builds its font cache, and when
  # that takes over 5 s (a loaded 2-core CI machine) a timer thread logs "Matplotlib is
  # building the font cache" to stderr: into whichever test is capturing stderr at that
  # moment, which fails a test that asserts a command printed one line (`reproduce`'s
  # start-up imports matplotlib on a second thread). So it is built here, before any test.
  del config
  import matplotlib.font_manager  # noqa: F401
