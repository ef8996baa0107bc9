"""The site's renderer (`docs/hooks/`) lives beside the site, not in the package: its
modules are importable by these tests alone."""

import pathlib
import sys

sys.path.insert(0, str(pathlib.Path(__file__).resolve().parents[2] / "docs" / "hooks"))
