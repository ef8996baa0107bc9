"""Writes every generated block of the README and the documentation into the committed
Markdown, so that a page reads the same on the repository as on the site.

    python docs/hooks/pages.py          # writes every page whose blocks are stale
    python docs/hooks/pages.py --check  # names each stale page, exit 1 (tests run it)

A block is an opening marker, the generated text, and its closer:

    <!-- results:KIND:PATH -->   a results file's tables (`results_pages.render`)
    <!-- headline -->            the best entry per problem (the README's first table)
    <!-- cli-help -->            each subcommand's usage and options, from the parser
    <!-- api-index -->           a table of every public name, from `fqi_mujoco.__all__`
    <!-- api-reference -->       mkdocstrings' `:::` line for each of them
    <!-- changelog -->           CHANGELOG.md
    <!-- citation-cff -->        CITATION.cff, as a YAML block
    <!-- two-commands -->        the README's two commands, for the home page
    <!-- task:DOMAIN/TASK -->     a registered task's page (docs/tasks/), closed by /task
    <!-- gallery -->             a video of the best entry on each task, from its run
    <!-- four-task-mean -->      the best planner rows' mean over the four reference tasks
    <!-- best-rows -->           each task's best row in the committed runs (the README's)
    <!-- best-rows-home -->      the same, linked from the site's home page

each closed by `<!-- /NAME -->` (`<!-- /results -->` for results). Blank lines around the
text keep Markdown from reading it as part of the HTML comment.
"""

import argparse
import contextlib
import inspect
import io
import json
import pathlib
import re
import sys

sys.path.insert(0, str(pathlib.Path(__file__).resolve().parent))  # Its renderer, beside it.
import best_rows
import results_pages

from fqi_mujoco.errors import ValidationError
from fqi_mujoco.studies.benchmark import study as benchmark_study

_ROOT = pathlib.Path(__file__).resolve().parents[2]
_DATA = _ROOT / "docs" / "results" / "data"

BLOCK = re.compile(
  r"<!-- (?P<open>results:(?P<kind>\w+):(?P<path>[^ ]+)|task:[\w/]+|[a-z-]+) -->\n"
  r"(?P<body>.*?)"
  r"<!-- /(?P<close>[a-z-]+) -->",
  re.S,
)

# The names of the API reference, by the module whose face they are.
FACES = ("fqi_mujoco", "fqi_mujoco.problems")


def _cli_help() -> str:
  from fqi_mujoco.cli import main as cli  # noqa: PLC0415

  parser = cli.build_parser()
  commands = next(a for a in parser._actions if isinstance(a, argparse._SubParsersAction))
  usages, sections = [], []
  for name, sub in commands.choices.items():
    with contextlib.redirect_stdout(io.StringIO()):
      usages.append(sub.format_usage().removeprefix("usage: ").rstrip())
      text = sub.format_help().rstrip()
    sections += ["", f"## `fqi-mujoco {name}`", "", "```text", text, "```"]
  return "\n".join(["```text", *usages, "```", *sections])


def _public(face: str) -> list[tuple[str, object]]:
  module = __import__(face, fromlist=["__all__"])
  return [(name, getattr(module, name)) for name in module.__all__]


def _kind(obj: object) -> str:
  if inspect.isclass(obj):
    return "exception" if issubclass(obj, BaseException) else "class"
  return "function" if callable(obj) else "constant"


def _summary(obj: object) -> str:
  """The docstring's first paragraph; a constant's value (its type's docstring is not its
  own)."""
  if _kind(obj) == "constant":
    shown = f"{len(obj)} entries" if isinstance(obj, dict) else f"`{obj!r}`"
    return f"{type(obj).__name__}: {shown}"
  first = (inspect.getdoc(obj) or "").split("\n\n")[0]
  return " ".join(first.split()).replace("|", "\\|")  # A cell's bars are the table's.


def _api_index() -> str:
  rows = []
  for face in FACES:
    for name, obj in _public(face):
      anchor = f"{face}.{name}"
      rows.append(f"| [`{anchor}`](#{anchor}) | {_kind(obj)} | {_summary(obj)} |")
  # In a div of its own, so that the stylesheet keeps its names whole, where a results
  # table's first column (an entry's settings) may break anywhere.
  table = "\n".join(["| name | kind | what it is |", "|---|---|---|", *rows])
  return f'<div class="api-index" markdown>\n\n{table}\n\n</div>'


def _directive(face: str, name: str, obj: object) -> str:
  """mkdocstrings' line for one name. The top-level folders `tasks/` and `models/` are
  the package's by pyproject's package-dir, which griffe's static reading does not follow
  (it cannot resolve `fqi_mujoco.tasks`): their names are written here from the imported
  object, its signature and its docstring."""
  home = getattr(obj, "__module__", "") or ""
  if not home.startswith(("fqi_mujoco.tasks", "fqi_mujoco.models")):
    return f"::: {face}.{name}"
  signature = f"{face}.{name}{inspect.signature(obj)}"  # type: ignore[arg-type]
  doc = inspect.getdoc(obj) or ""
  heading = f'<h2 id="{face}.{name}"><code>{face}.{name}</code></h2>'
  return f"{heading}\n\n```text\n{signature}\n```\n\n{doc}"


def _api_reference() -> str:
  return "\n\n".join(_directive(face, n, obj) for face in FACES for n, obj in _public(face))


def _changelog() -> str:
  return (_ROOT / "CHANGELOG.md").read_text().strip()


def _two_commands() -> str:
  """The README's two commands (its hand-written blocks, which CI runs), for the home page."""
  readme = (_ROOT / "README.md").read_text()
  found = {m["open"]: m["body"].strip() for m in BLOCK.finditer(readme)}
  return (
    "The main job, the paper's experiment (Section VI), from a fresh clone: it writes "
    "results, figures and a video to `results/`.\n\n"
    f"{found['main-command']}\n\n"
    "The tests, with off-screen EGL rendering (what CI runs):\n\n"
    f"{found['test-command']}"
  )


def task_page_name(problem_name: str) -> str:
  """The file of a task's page under docs/tasks/: "acrobot/swingup" -> "acrobot-swingup.md"."""
  return problem_name.replace("/", "-") + ".md"


def _task(problem_name: str) -> str:
  """One registered task, from its registration and its environment: its state, actions,
  reward, runs, success rule, goal, Gymnasium id and the best entries of the committed
  runs."""
  from fqi_mujoco import problems  # noqa: PLC0415

  problem = problems.named(problem_name)
  env = problem.environment()
  partition, spec = problem.partition(env), env.action_spec()
  ts = env.control_timestep()
  state = ", ".join(f"`{d.name}`" for d in partition.dimensions)
  sizes = " x ".join(str(len(d.cores)) for d in partition.dimensions)
  low, high = spec.minimum.tolist(), spec.maximum.tolist()
  if problem.protocol.fixed:
    runs = (
      f"{len(problem.protocol.starts)} fixed starts, {problem.protocol.seconds:g} s each, "
      f"scored by the return discounted by {problem.protocol.gamma:g} a step; "
      f"{len(problem.protocol.tuning_starts)} other starts for tuning"
    )
  else:
    runs = (
      f"the task's own random start, seeded (episode k: `random = seed + k`), "
      f"{problem.steps_per_run(env)} control steps, scored by the sum of its rewards "
      f"(at most {problem.steps_per_run(env)}); seeds 0-2 are the tuning sweeps', and each "
      f"run's page names the seeds it scored"
    )
  reward = " ".join((inspect.getdoc(type(env.task)) or "").split("\n\n")[0].split())
  rows = [
    ("state (qpos, qvel)", f"{len(partition.dimensions)} dimensions: {state}"),
    ("actions", f"{spec.shape[0]} actuator(s), from {low} to {high}; fuzzy Q-iteration's "
                f"{len(problem.actions(env))} discrete actions"),
    ("control period", f"{ts:g} s (fuzzy Q-iteration's model: {problem.action_repeat} of "
                       f"them)"),
    ("reward", f"the task's own ({type(env.task).__module__}.{type(env.task).__name__}: "
               f"{reward})"),
    ("runs", runs),
    ("success", problem.success.description() if problem.success else "none registered"),
    ("planning goal", problem.goal.description if problem.goal else "none registered"),
    ("fuzzy Q-iteration's partition", f"{sizes} = {problem.n_sets:,} cores, gamma "
                                      f"{problem.gamma:g}"),
    ("Gymnasium id", f"`{problem.gym_id}`" if problem.gym_id else "none"),
  ]  # fmt: skip
  table = "\n".join(["| | |", "|---|---|", *(f"| {k} | {v} |" for k, v in rows)])
  best = best_rows.most_episodes_first(best_rows.best_rows(problem_name))
  lines = [
    f"| {r['controller']} | {r['mean']:.1f} | {r['min']:.1f} | {len(r['returns'])} | "
    f"[{run}](../results/{_page_of_run(run)}) |"
    for r, run in best[:5]
  ]
  entries = "\n".join(
    ["| entry | mean | min | runs | from the run of |", "|---|---|---|---|---|", *lines]
  )
  return (
    f"{table}\n\nIts best entries in the committed runs, held out, those on the most "
    f"episodes first (so that the means next to each other are on the same seeds):\n\n"
    f"{entries}"
  )


def _page_of_run(run: str) -> str:
  """The results page that renders a run's benchmark.json (the first, in the pages'
  order), found by its marker, so that a task page links where the run is shown.

  Raises:
    ValidationError: no results page renders the run.
  """
  marker = f"<!-- results:benchmark:{run}/benchmark.json -->"
  for page in sorted((_ROOT / "docs" / "results").glob("*.md")):
    if marker in page.read_text():
      return page.name
  raise ValidationError(f"no results page renders {run}/benchmark.json")


def _gallery() -> str:
  """A video of the best entry on each task: each run under `results/data/gallery/`, its
  first episode (or the arm's x0) filmed by the benchmark itself, with how it was made."""
  from fqi_mujoco import problems  # noqa: PLC0415

  found = {}
  for path in sorted((_DATA / "gallery").glob("*/benchmark.json")):
    payload = json.loads(path.read_text())
    for row in payload["rows"]:
      key = benchmark_study.cell_key(row["controller"], row["problem"])
      if f"videos/{key}" not in payload["files"]:
        raise ValueError(f"{path}: no video of {key}")
      first = row["starts"][0]["discounted_return"] if "starts" in row else row["returns"][0]
      what = "from x0, discounted box return" if "starts" in row else "seed 100, return"
      found[row["problem"]] = (row, key, f"{what} {first:.1f}", path)
  parts = []
  for problem in problems.registered():
    if problem.name not in found:
      continue
    row, key, score, path = found[problem.name]
    src = f"../assets/gallery/{key}.webm"  # From docs/gallery/index.md: repository and site.
    parts += [
      f"## {problem.name}: `{row['controller']}`",
      "",
      f'<video src="{src}" width="320" height="240" controls loop muted playsinline></video>',
      "",
      f"Its first run ({score}; [the video file]({src})). "
      + provenance_line(path).replace("*Made by* ", "Made by "),
      "",
    ]
  return "\n".join(parts)


def _best_of_each(results: str) -> str:
  """Each registered task's best row in the committed runs, linked from a page whose
  results folder is at `results` (the README's "docs/results/", the home page's
  "results/")."""
  from fqi_mujoco import problems  # noqa: PLC0415

  return best_rows.best_of_each(problems.names(), lambda run: results + _page_of_run(run))


def _citation() -> str:
  return "```yaml\n" + (_ROOT / "CITATION.cff").read_text().strip() + "\n```"


_WRITERS = {
  "headline": lambda: results_pages.render("headline", _DATA / "planners" / "benchmark.json"),
  "cli-help": _cli_help,
  "api-index": _api_index,
  "api-reference": _api_reference,
  "changelog": _changelog,
  "citation-cff": _citation,
  "two-commands": _two_commands,
  "gallery": _gallery,
  "four-task-mean": lambda: best_rows.four_task_mean(_page_of_run),
  "best-rows": lambda: _best_of_each("docs/results/"),
  "best-rows-home": lambda: _best_of_each("results/"),
}


# Blocks written by hand, which other checks read (.ci/run runs the README's test command).
_BY_HAND = ("main-command", "test-command")


_LIBRARIES = (
  ("python", "Python"), ("mujoco", "MuJoCo"), ("dm_control", "dm_control"),
  ("numpy", "numpy"), ("fqi_mujoco", "fqi-mujoco"),
)  # fmt: skip


def _wall(seconds: float) -> str:
  minutes, s = divmod(round(seconds), 60)
  hours, m = divmod(minutes, 60)
  return f"{hours} h {m} min" if hours else f"{m} min {s} s" if m else f"{s} s"


def provenance_line(path: pathlib.Path) -> str:
  """How a results file was made, from what it records (`storage.provenance.record`):
  its command, dates, wall time, machine, commit and versions; what it lacks, said."""
  payload = json.loads(path.read_text())
  if "transcribed" in payload:  # Other authors' figures, not a run of this project.
    return f"*Transcribed* {payload['transcribed']}; not a run of this project."
  versions, run = payload.get("versions"), payload.get("run")
  shown = ", ".join(
    f"{label} {versions[key]}" for key, label in _LIBRARIES if versions and key in versions
  )
  if run is None:
    if not versions:
      return (
        "*Made by:* this file records neither its command nor its versions (it predates "
        "that record); the text of this page says how and when it was made."
      )
    return (
      f"*Made with* {shown}. This file predates the record of its command, dates and "
      f"machine; the text of this page gives them."
    )
  command = f"`{run['command']}`" if run.get("command") else "a call from Python"
  when = run["finished_utc"][:16].replace("T", " ") + " UTC"
  wall = "" if run.get("wall_s") is None else f" ({_wall(run['wall_s'])} wall)"
  commit = f", commit {run['commit']}" if run.get("commit") else ""
  return (
    f"*Made by* {command}, finished {when}{wall}, on {run['cpu']} ({run['cores']} cores)"
    f"{commit}; {shown}."
  )


def _written_by_name(name: str) -> str:
  if name.startswith("task:"):
    return _task(name.removeprefix("task:"))
  return _WRITERS[name]()


def render_block(match: re.Match[str]) -> str:
  """The block with its text written anew (a hand-written block as it is).

  Raises:
    ValueError: a closer that is not its opener's, or an unknown block.
  """
  name = "results" if match["kind"] else match["open"].split(":")[0]
  if name in _BY_HAND:
    return match[0]
  if match["close"] != name:
    raise ValueError(f"<!-- {match['open']} --> is closed by <!-- /{match['close']} -->")
  if match["kind"]:
    path = _DATA / match["path"]
    body = f"{results_pages.render(match['kind'], path).strip()}\n\n{provenance_line(path)}"
  elif name in _WRITERS or name == "task":
    body = _written_by_name(match["open"])
  else:
    raise ValueError(f"unknown block <!-- {name} -->; known: results, {', '.join(_WRITERS)}")
  return f"<!-- {match['open']} -->\n\n{body.strip()}\n\n<!-- /{name} -->"


def written(text: str) -> str:
  """`text` with every block's text written anew."""
  return BLOCK.sub(render_block, text)


def pages() -> list[pathlib.Path]:
  """The README and every page of the site (not the results files' own folders)."""
  docs = [p for p in sorted((_ROOT / "docs").rglob("*.md")) if _DATA not in p.parents]
  return [_ROOT / "README.md", *docs]


def stale() -> list[pathlib.Path]:
  """The pages whose committed text differs from what `written` makes of it."""
  return [p for p in pages() if written(p.read_text()) != p.read_text()]


if __name__ == "__main__":
  check = "--check" in sys.argv[1:]
  out_of_date = stale()
  for page in out_of_date:
    where = page.relative_to(_ROOT)
    if check:
      print(f"{where}: stale; run python docs/hooks/pages.py", file=sys.stderr)
    else:
      page.write_text(written(page.read_text()))
      print(f"wrote {where}")
  sys.exit(1 if check and out_of_date else 0)
