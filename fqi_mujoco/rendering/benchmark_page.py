"""The benchmark's offline page (`index.html`): its table, plots and videos, relative paths.

The page says which episodes, seeds and starts produced it, shows the learning curves only
when a learned entry ran, and the videos' section only when there are videos. A script
marks each video `data-state="loaded"` (or "error") once the browser has decoded it, so
that a headless browser can check it plays.
"""

from collections.abc import Mapping, Sequence
import html
from typing import Any

__all__ = ["page", "protocol_line"]

_STYLE = (
  "body{font-family:sans-serif;margin:2em}table{border-collapse:collapse}"
  "td,th{border:1px solid #999;padding:4px 8px}figure{display:inline-block;margin:8px}"
  "video{width:320px}"
)

_MARK_LOADED = """<script>
for (const v of document.querySelectorAll("video")) {
  const mark = (s) => { v.dataset.state = s; };
  v.addEventListener("loadeddata", () => mark("loaded"));
  v.addEventListener("error", () => mark("error"));
  if (v.readyState >= 2) mark("loaded");
}
</script>"""


def protocol_line(*, episodes: int, seed: int, rows: Sequence[Mapping[str, Any]]) -> str:
  """What produced the table: the episodes and seeds, and each fixed-start problem's
  starts (the rows' own)."""
  parts = []
  if any("starts" not in r for r in rows):
    parts.append(f"episodes: {episodes}, seeds {seed} to {seed + episodes - 1}")
  for problem in dict.fromkeys(r["problem"] for r in rows if "starts" in r):
    starts = next(r["starts"] for r in rows if r["problem"] == problem)
    parts.append(f"{problem}: {len(starts)} fixed starts, the first {starts[0]['x0']}")
  return "; ".join(parts)


def page(
  header: Sequence[str],
  cells: Sequence[Sequence[str]],
  videos: Mapping[str, str],
  learned: bool,
  protocol: str,
  aggregate: Sequence[str] = (),
) -> str:
  """index.html: the table under its header, the plots, the aggregate across tasks (its
  markdown lines, shown as preformatted text, with its plot), and the videos."""
  head = "".join(f"<th>{html.escape(h)}</th>" for h in header)
  body = "".join(
    "<tr>" + "".join(f"<td>{html.escape(c)}</td>" for c in row) + "</tr>" for row in cells
  )
  parts = [
    '<!doctype html>\n<html lang="en"><head><meta charset="utf-8">',
    f"<title>fqi-mujoco controllers benchmark</title><style>{_STYLE}</style></head><body>",
    "<h1>Controllers benchmark</h1>",
    f'<p id="protocol">{html.escape(protocol)}</p>',
    f'<table id="results"><thead><tr>{head}</tr></thead><tbody>{body}</tbody></table>',
    '<h2>Returns</h2><img src="returns.png" alt="interquartile mean and interval per problem">',
    '<h2>Return against compute</h2><img src="compute.png" alt="return against compute">',
  ]
  if aggregate:
    text = html.escape("\n".join(aggregate).strip())
    parts += [
      f'<h2>Across tasks</h2><pre id="aggregate">{text}</pre>',
      '<img src="aggregate.png" alt="performance profiles and probability of improvement">',
    ]
  if learned:
    parts.append(
      '<h2>Learning curves</h2><img src="learning.png" alt="return against environment steps">'
    )
  if videos:
    clips = "".join(
      f'<figure><video controls muted preload="auto" src="{html.escape(src)}"></video>'
      f"<figcaption>{html.escape(name)}</figcaption></figure>"
      for name, src in videos.items()
    )
    parts += [f"<h2>Videos</h2>{clips}", _MARK_LOADED]
  return "\n".join([*parts, "</body></html>", ""])
