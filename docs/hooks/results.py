"""MkDocs hook: each results page's tables from its committed results file, and the
command line's reference from its parser, at build time (so neither can drift)."""

import contextlib
import io
import pathlib
import sys

from fqi_mujoco.cli import main as cli

sys.path.insert(0, str(pathlib.Path(__file__).resolve().parent))  # Its renderer, beside it.
import results_pages

_DATA = pathlib.Path(__file__).resolve().parents[1] / "results" / "data"


def _help() -> str:
  parser = cli.build_parser()
  sections = ["```", parser.format_help().rstrip(), "```"]
  commands = next(a for a in parser._actions if a.__class__.__name__ == "_SubParsersAction")
  for name, sub in commands.choices.items():
    with contextlib.redirect_stdout(io.StringIO()):
      text = sub.format_help().rstrip()
    sections += ["", f"### `fqi-mujoco {name}`", "", "```", text, "```"]
  return "\n".join(sections)


def on_page_markdown(markdown: str, page, config, files) -> str:
  markdown = results_pages.replace_markers(markdown, _DATA)
  if "<!-- cli-help -->" in markdown:
    markdown = markdown.replace("<!-- cli-help -->", _help())
  return markdown
