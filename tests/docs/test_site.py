"""The documentation site: it builds with --strict, its results pages are their committed
files' numbers, it opens in a real browser with its navigation, tables and images, and
every Python block on its pages and in the README runs."""

import html
import importlib
import inspect
import json
import os
import pathlib
import re
import subprocess
import sys

import best_rows
import pages
from PIL import Image
import pytest
import results_pages

from support import browser

_ROOT = pathlib.Path(__file__).resolve().parents[2]

_DATA = _ROOT / "docs" / "results" / "data"


@pytest.fixture(scope="module")
def site(tmp_path_factory):
  out = tmp_path_factory.mktemp("site")
  result = subprocess.run(
    [sys.executable, "-m", "mkdocs", "build", "--strict", "-q", "-d", str(out)],
    cwd=_ROOT, capture_output=True, text=True, timeout=600,
    env={**os.environ, "NO_MKDOCS_2_WARNING": "1"},
  )  # fmt: skip
  assert result.returncode == 0, result.stderr
  return out


@pytest.mark.slow
def test_the_site_builds_strict_and_every_page_is_in_the_navigation(site):
  pages = sorted(p.relative_to(_ROOT / "docs").as_posix() for p in (_ROOT / "docs").rglob("*.md"))
  config = (_ROOT / "mkdocs.yml").read_text()
  assert [p for p in pages if not p.startswith("results/data/") and p not in config] == []
  assert (site / "reference" / "api" / "index.html").read_text().count("fqi_mujoco.score") >= 1


def test_the_sitemap_lists_every_page(site):
  sitemap = (site / "sitemap.xml").read_text()
  built = sorted(p.relative_to(site).parent.as_posix() for p in site.rglob("index.html"))
  listed = re.findall(r"<loc>https://fqi-mujoco\.github\.io/fqi-mujoco/(.*?)</loc>", sitemap)
  assert built and sorted(x.rstrip("/") or "." for x in listed) == built


def _tables(page: str) -> list[list[list[str]]]:
  """Every table of a built page: its rows of cell texts, the header first."""
  out = []
  for table in re.findall(r"<table>.*?</table>", page, re.S):
    rows = re.findall(r"<tr>(.*?)</tr>", table, re.S)
    cells = [re.findall(r"<t[dh][^>]*>(.*?)</t[dh]>", r, re.S) for r in rows]
    out.append([[html.unescape(re.sub("<.*?>", "", c)).strip() for c in row] for row in cells])
  return out


def _markdown_tables(text: str) -> list[list[list[str]]]:
  """Every pipe table of a markdown text: its rows of cell texts, the header first."""
  out, current = [], []
  for line in [*text.splitlines(), ""]:
    if line.startswith("|") and not line.startswith("|---"):
      cells = [c.strip() for c in line.strip().strip("|").split(" | ")]
      current.append([re.sub(r"\*\*|`", "", c).strip() for c in cells])
    elif not line.startswith("|---") and current:
      out.append(current)
      current = []
  return out


_RESULTS_PAGES = sorted((_ROOT / "docs" / "results").glob("*.md"))


@pytest.mark.parametrize("page", _RESULTS_PAGES, ids=lambda p: p.stem)
def test_a_results_page_types_no_table_it_renders_each_from_a_committed_file(page):
  text = page.read_text()
  typed = pages.BLOCK.sub("", text)  # Outside the generated blocks.
  assert [line for line in typed.splitlines() if line.startswith("|")] == [], (
    f"{page.name} has a typed table: render it from a file under docs/results/data/"
  )
  markers = list(results_pages.MARKER.finditer(text))
  assert markers, f"{page.name} renders no results"
  for m in markers:
    assert (_DATA / m["path"]).is_file(), m["path"]


@pytest.mark.parametrize("table", sorted(_DATA.glob("*/benchmark.md")), ids=lambda p: p.parent.name)
def test_a_committed_runs_table_is_the_rendering_of_its_manifest(table):
  # The page and the run's own benchmark.md are one function of benchmark.json.
  assert results_pages.render("benchmark", table.with_suffix(".json")) == table.read_text()


@pytest.mark.slow
@pytest.mark.parametrize("page", _RESULTS_PAGES, ids=lambda p: p.stem)
def test_a_built_results_page_has_its_files_numbers_cell_by_cell(site, page):
  built = _tables((site / "results" / page.stem / "index.html").read_text())
  expected = [
    table
    for m in results_pages.MARKER.finditer(page.read_text())
    for table in _markdown_tables(results_pages.render(m["kind"], _DATA / m["path"]))
  ]
  assert len(built) >= len(expected) > 0
  for table in expected:  # Every rendered table is on the page, row by row, cell by cell.
    assert table in built, f"{page.name}: a table of its file is not on the page: {table[0]}"


@pytest.mark.slow
def test_the_planners_page_has_its_files_numbers(site):
  payload = json.loads((_DATA / "planners" / "benchmark.json").read_text())
  tables = _tables((site / "results" / "planners" / "index.html").read_text())
  targets = next(t for t in tables if t[0][0] == "problem" and "verdict" in t[0])
  assert len(targets) == 1 + 7 and {row[-1] for row in targets[1:]} <= {"met", "missed"}
  cells = next(t for t in tables if t[0][0] == "controller")
  header, body = cells[0], cells[1:]
  assert header[:3] == ["controller", "problem", "mean"]
  assert len(body) == len(payload["rows"])
  for row, shown in zip(payload["rows"], body):
    assert shown[0] == row["controller"] and shown[1] == row["problem"]
    assert shown[2] == f"{row['mean']:.1f}" and shown[3] == f"{row['min']:.1f}"


def test_every_page_holds_what_its_generated_blocks_render():
  # The results tables, the README's headline, the CLI's help, the API index and the
  # changelog are written into the committed Markdown (python docs/hooks/pages.py), so a
  # page reads the same on the repository as on the site.
  assert [p.relative_to(_ROOT).as_posix() for p in pages.stale()] == []
  assert len((_ROOT / "README.md").read_text().splitlines()) <= 200


def test_a_stale_block_is_found_and_rewritten():
  page = "# A page\n\n<!-- changelog -->\n\nold text\n\n<!-- /changelog -->\n"
  changed = pages.written(page)
  assert "old text" not in changed and "## Unreleased" in changed
  assert pages.written(changed) == changed
  with pytest.raises(ValueError, match="closed by <!-- /results -->"):
    pages.written("<!-- changelog -->\nx\n<!-- /results -->")


def test_the_api_reference_names_every_public_name():
  text = (_ROOT / "docs" / "reference" / "api.md").read_text()
  for face in pages.FACES:
    for name, _ in pages._public(face):
      assert f"[`{face}.{name}`](#{face}.{name})" in text  # The index's row...
      assert f"::: {face}.{name}" in text or f'id="{face}.{name}"' in text  # ...its entry.


def _annotated_types(obj) -> set[type]:
  """The classes a function's (or a class's __init__'s) signature is annotated with, at any
  depth of its annotations (`Sequence[Problem] | None` gives Problem)."""
  import typing

  target = obj.__init__ if inspect.isclass(obj) else obj
  try:
    hints = typing.get_type_hints(target)
  except (NameError, TypeError):  # A name only the type checker imports: not shown linked.
    return set()
  found, todo = set(), list(hints.values())
  while todo:
    hint = todo.pop()
    if inspect.isclass(hint) and typing.get_origin(hint) is None:
      found.add(hint)
    todo.extend(typing.get_args(hint))
  return found


@pytest.mark.slow
def test_each_api_entry_links_the_public_types_its_signature_names(site):
  # An entry whose signature takes or returns another public type links to that type's
  # own entry (mkdocstrings' signature cross-references), as SB3's reference does.
  import fqi_mujoco

  built = (site / "reference" / "api" / "index.html").read_text()
  # A class may have two entries, one per face (Problem is fqi_mujoco's and problems').
  anchors: dict[type, set[str]] = {}
  for face in pages.FACES:
    module = importlib.import_module(face)
    for name in module.__all__:
      if inspect.isclass(getattr(module, name)):
        anchors.setdefault(getattr(module, name), set()).add(f"{face}.{name}")
  starts = {n: built.find(f'id="fqi_mujoco.{n}"') for n in fqi_mujoco.__all__}
  missing, checked = [], 0
  for name in fqi_mujoco.__all__:
    obj = getattr(fqi_mujoco, name)
    if not callable(obj):
      continue
    start = starts[name]
    assert start >= 0, f"{name} has no entry"
    stop = min([s for s in starts.values() if s > start] + [len(built)])
    section = built[start:stop]
    for kind in _annotated_types(obj):
      if kind in anchors and kind is not obj:
        checked += 1
        if not any(f'href="#{a}"' in section for a in anchors[kind]):
          missing.append(f"{name} -> {kind.__name__}")
  assert checked >= 10 and missing == [], missing


def test_the_readme_links_every_page_of_the_site():
  readme = (_ROOT / "README.md").read_text()
  pages = sorted(p.relative_to(_ROOT).as_posix() for p in (_ROOT / "docs").rglob("*.md"))
  pages = [p for p in pages if not p.startswith("docs/results/data/")]
  assert [p for p in pages if f"]({p})" not in readme] == []


@pytest.mark.slow
@pytest.mark.parametrize(
  "page", ["index.html", "results/benchmark/index.html", "results/planners/index.html"]
)
def test_a_page_renders_in_chromium_with_its_navigation_tables_and_images(site, page, tmp_path):
  dom = subprocess.run(
    [browser.chromium(), *browser.FLAGS, f"--user-data-dir={tmp_path / 'profile'}",
     "--virtual-time-budget=5000", "--dump-dom", (site / page).as_uri()],
    capture_output=True, text=True, timeout=120,
  ).stdout  # fmt: skip
  assert 'class="md-nav' in dom and "The reproduction" in dom  # Material's navigation.
  images = re.findall(r'<img[^>]*src="([^"]+)"', dom)
  if page == "index.html":
    assert any(src.endswith(".gif") for src in images)
  else:
    assert "<table>" in dom and "P(row improves on column)" in dom
  for src in images:  # Each image the browser was given is there and decodes.
    with Image.open((site / page).parent / src) as image:
      assert image.size[0] > 0


# A Python block, and what the page says it prints ("It prints (about N s ...):" and a
# text block), where it says so.
_BLOCK = re.compile(
  r"```python\n(?P<code>.*?)```\n(?:\n[^\n]*[Ii]t prints[^\n]*:\n\n```text\n(?P<out>.*?)```)?",
  re.S,
)


def _python_blocks() -> list[tuple[str, int, str, str | None]]:
  out = []
  for path in [_ROOT / "README.md", *sorted((_ROOT / "docs").rglob("*.md"))]:
    for k, m in enumerate(_BLOCK.finditer(path.read_text())):
      out.append((path.relative_to(_ROOT).as_posix(), k, m["code"], m["out"]))
  return out


def test_every_tutorial_block_shows_what_it_prints():
  blocks = _python_blocks()
  assert len(blocks) >= 7 and [b[:2] for b in blocks if b[3] is None] == []


@pytest.mark.slow
@pytest.mark.parametrize("where, index, code, printed", _python_blocks(), ids=lambda v: str(v)[:40])
def test_every_python_block_runs_and_prints_what_its_page_says(
  where, index, code, printed, tmp_path
):
  # Each in its own interpreter, from another folder: nothing leaks between examples.
  result = subprocess.run(
    [sys.executable, "-c", code], cwd=tmp_path, capture_output=True, text=True, timeout=600,
    env={**os.environ, "PYTHONPATH": os.pathsep.join([str(_ROOT / "tests"), *sys.path])},
  )  # fmt: skip
  assert result.returncode == 0, f"{where} block {index + 1} failed:\n{result.stderr}"
  assert result.stdout == printed, f"{where} block {index + 1} printed {result.stdout!r}"


# Injected into a copy of each built page: every table's width against its container's.
_MEASURE = """<script>
window.addEventListener("load", () => {
  const rows = [...document.querySelectorAll("article table")].map((t) => {
    const box = t.closest(".md-typeset__scrollwrap") || t.parentElement;
    return [t.getBoundingClientRect().width, box.clientWidth, t.rows[0].innerText.slice(0, 50)];
  });
  const out = document.createElement("pre");
  out.id = "table-widths";
  out.textContent = JSON.stringify(rows);
  document.body.appendChild(out);
});
</script>"""


@pytest.mark.slow
def test_no_table_is_wider_than_its_page_at_1280_px(site, tmp_path):
  # Every built page, at a 1280 px wide window in chromium: a table wider than its
  # container hides its last columns behind a scroll bar.
  overflowing, measured = [], 0
  for page in sorted(site.rglob("index.html")):
    probe = page.with_name("probe.html")
    probe.write_text(page.read_text().replace("</body>", _MEASURE + "</body>"))
    dom = subprocess.run(
      [browser.chromium(), *browser.FLAGS, f"--user-data-dir={tmp_path / 'profile'}",
       "--window-size=1280,900", "--virtual-time-budget=5000", "--dump-dom", probe.as_uri()],
      capture_output=True, text=True, timeout=120,
    ).stdout  # fmt: skip
    probe.unlink()
    found = re.search(r'<pre id="table-widths">(.*?)</pre>', dom, re.S)
    assert found, f"{page.relative_to(site)}: the measuring script did not run"
    for width, room, head in json.loads(html.unescape(found[1])):
      measured += 1
      if width > room + 1:
        overflowing.append(f"{page.relative_to(site).parent}: {width:.0f} > {room} px: {head}")
  assert measured > 50 and overflowing == []


@pytest.mark.slow
def test_no_page_italicises_a_piece_of_math(site):
  # theta* followed by another asterisk (u_{j_i*}, a bold phrase) turns the text between
  # into italics: the distance to theta* would read as a distance to theta.
  found = [
    f"{page.relative_to(site).parent}: {em}"
    for page in sorted(site.rglob("index.html"))
    for em in re.findall(r"<em>(.*?)</em>", page.read_text(), re.S)
    if any(mark in em for mark in ("theta", "_", "{", "}"))
  ]
  assert found == []


# "above" and "below" as comparisons ("below 1", "above 10%", "below every other entry").
_COMPARISON = re.compile(r"\b(above|below)\s+(-?\d|one\b|every\b|fuzzy\b)", re.I)
# Words about how the project is made, which a reader of the pages cannot follow.
_DEVELOPMENT = re.compile(r"\b(issues?|sessions?|sprints?|milestones?|this round)\b", re.I)


def test_no_page_points_above_or_below_nor_speaks_of_its_making():
  # A page is read on its own (on the site, on the repository, by a search's link): "the
  # run above" points at nothing there. Name what is meant instead.
  found = []
  for page in pages.pages():
    for number, line in enumerate(page.read_text().splitlines(), 1):
      where = f"{page.relative_to(_ROOT)}:{number}"
      pointers = [m for m in re.finditer(r"\b(above|below)\b", line, re.I)]
      found += [
        f"{where}: {line.strip()[:80]}" for m in pointers if not _COMPARISON.match(line, m.start())
      ]
      found += [f"{where}: {m[0]!r}" for m in _DEVELOPMENT.finditer(line)]
  assert found == []


def test_the_pointer_check_can_fail():
  assert _COMPARISON.match("above 10%") and _COMPARISON.match("below every other entry")
  assert _COMPARISON.match("above, the run") is None
  assert _DEVELOPMENT.search("the issue's targets") and _DEVELOPMENT.search("in this round")


def test_a_results_block_says_how_its_file_was_made(tmp_path):
  path = tmp_path / "sweep.json"
  run = {
    "command": "fqi-mujoco tune mpc", "started_utc": "2026-12-19T00:05:12+00:00",
    "finished_utc": "2026-12-19T00:36:03+00:00", "wall_s": 1851.0, "cpu": "AMD EPYC",
    "cores": 2, "commit": "3943c32a2f74",
  }  # fmt: skip
  path.write_text(json.dumps({"versions": {"mujoco": "4.1.0", "python": "3.11.7"}, "run": run}))
  line = pages.provenance_line(path)
  assert line.startswith("*Made by* `fqi-mujoco tune mpc`, finished 2026-12-19 00:36 UTC")
  assert "(30 min 51 s wall), on AMD EPYC (2 cores), commit 3943c32a2f74;" in line
  assert line.endswith("Python 3.11.7, MuJoCo 4.1.0.")
  path.write_text(json.dumps({"rows": []}))  # A file from before the record: said so.
  assert "records neither its command nor its versions" in pages.provenance_line(path)


def test_every_registered_task_has_its_page_and_every_task_page_a_task():
  from fqi_mujoco import problems

  expected = {pages.task_page_name(p.name) for p in problems.registered()}
  assert {p.name for p in (_ROOT / "docs" / "tasks").glob("*.md")} == expected
  for problem in problems.registered():
    text = (_ROOT / "docs" / "tasks" / pages.task_page_name(problem.name)).read_text()
    assert f"<!-- task:{problem.name} -->" in text and f"`{problem.gym_id}`" in text


def test_a_task_page_lists_each_result_once(tmp_path, monkeypatch):
  # The same entry run again with the same returns (a side-by-side baseline) is one result;
  # with other returns (other episodes) it is another, and both are listed.
  row = {"controller": "fqi", "problem": "pendulum/swingup", "mean": 9.0, "min": 8.0}
  runs = {"a": [9.0, 9.0], "b": [9.0, 9.0], "c": [8.0, 10.0]}
  for run, returns in runs.items():
    (tmp_path / run).mkdir()
    (tmp_path / run / "benchmark.json").write_text(
      json.dumps({"rows": [{**row, "returns": returns}]})
    )
  monkeypatch.setattr(best_rows, "_DATA", tmp_path)
  monkeypatch.setattr(best_rows, "RUNS", tuple(runs))
  monkeypatch.setattr(pages, "_page_of_run", lambda run: "benchmark.md")
  listed = [line for line in pages._task("pendulum/swingup").splitlines() if "| fqi |" in line]
  assert [line.rsplit("[", 1)[1].split("]")[0] for line in listed] == ["a", "c"]


def test_no_page_skips_a_heading_level_and_no_two_nav_items_share_a_name():
  skips = []
  for page in pages.pages():
    previous, fenced = 0, False
    for line in page.read_text().splitlines():
      fenced ^= line.startswith("```")
      level = len(line) - len(line.lstrip("#")) if line.startswith("#") and not fenced else 0
      if level and line[level : level + 1] == " ":
        if previous and level > previous + 1:
          skips.append(f"{page.relative_to(_ROOT)}: {line}")
        previous = level
  assert skips == []
  names = re.findall(
    r"^\s*- ([^:\n]+):", (_ROOT / "mkdocs.yml").read_text().split("nav:", 1)[1], re.M
  )
  assert len(names) == len(set(names)), sorted(n for n in names if names.count(n) > 1)


def test_every_figure_is_drawn_at_the_width_it_is_shown():
  # At 1280 px a page shows a figure at most about 960 px wide: one drawn wider (a row of
  # six panels at 2400 px) is shrunk until its 10 pt text is a few pixels high.
  wide = {}
  for path in sorted((_ROOT / "docs" / "assets").rglob("*.png")):
    with Image.open(path) as image:
      if image.size[0] > 1000:
        wide[path.relative_to(_ROOT).as_posix()] = image.size
  assert wide == {}


def test_the_gallery_films_every_registered_task_and_each_video_is_there():
  from fqi_mujoco import problems

  text = (_ROOT / "docs" / "gallery" / "index.md").read_text()
  for problem in problems.registered():
    assert f"## {problem.name}: " in text, problem.name
  sources = re.findall(r'<video src="([^"]+)"', text)
  assert len(sources) == len(problems.registered())
  for src in sources:
    assert (_ROOT / "docs" / "gallery" / src).stat().st_size > 10_000, src


_VIDEO_STATES = """<script>
window.addEventListener("load", () => { setTimeout(() => {
  const out = document.createElement("pre");
  out.id = "video-states";
  out.textContent = JSON.stringify([...document.querySelectorAll("video")].map(
    (v) => [v.readyState, v.videoWidth, v.error ? v.error.code : null]));
  document.body.appendChild(out);
}, 2000); });
</script>"""


@pytest.mark.slow
def test_every_gallery_video_plays_in_chromium(site, tmp_path):
  page = site / "gallery" / "index.html"
  probe = page.with_name("probe.html")
  probe.write_text(page.read_text().replace("</body>", _VIDEO_STATES + "</body>"))
  dom = subprocess.run(
    [browser.chromium(), *browser.FLAGS, f"--user-data-dir={tmp_path / 'profile'}",
     "--virtual-time-budget=8000", "--dump-dom", probe.as_uri()],
    capture_output=True, text=True, timeout=120,
  ).stdout  # fmt: skip
  probe.unlink()
  found = re.search(r'<pre id="video-states">(.*?)</pre>', dom, re.S)
  assert found, "the probe did not run"
  states = json.loads(html.unescape(found[1]))
  assert len(states) >= 6
  # Each decoded its first frame at least (HAVE_CURRENT_DATA), 320 px wide, no error.
  assert all(ready >= 2 and width == 320 and error is None for ready, width, error in states)
